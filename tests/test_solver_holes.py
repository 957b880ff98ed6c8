"""Regression tests for the solver's former holes, each at parameters other than the ones first reported."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_solver import Reference
from thread_counts import on_every_thread_count

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import GaitTask

RNG = np.random.default_rng(20261213)


# -- tied contacts: a rigid group is one contact with the summed friction --------------------------------------


def _chain_with_rigid_tail(n_rigid: int, gap: float, mu: float, period: float) -> ce.DiscreteCrawler:
    links = [ce.Fourier(period, 0.04, sin=(0.012,), cos=(0.004,))] + [gap] * (n_rigid - 1)
    return ce.DiscreteCrawler(masses=(0.2,) + (0.1,) * n_rigid, friction=ce.dry(mu), period=period, links=links)


@pytest.mark.parametrize("n_rigid,gap,mu,period", [(4, 0.02, 0.4, 0.7), (3, 0.05, 0.25, 0.3), (6, 0.01, 0.6, 1.1)])
def test_rigid_tail_equals_one_merged_mass(n_rigid, gap, mu, period):
    tied = _chain_with_rigid_tail(n_rigid, gap, mu, period)
    offset = gap * (n_rigid - 1) / 2  # barycentre of the equal masses of the tail, from its first mass
    merged = ce.DiscreteCrawler(
        masses=(0.2, 0.1 * n_rigid),
        friction=[ce.dry(mu), ce.dry(mu * n_rigid)],
        period=period,
        links=[ce.Affine(tied.links[0], 1.0, offset)],
    )
    a, b = ce.limit_cycle(tied), ce.limit_cycle(merged)
    assert a.converged and a.unique == b.unique
    assert a.average_velocity == pytest.approx(b.average_velocity, rel=1e-9, abs=1e-14)
    assert (a.alpha, a.beta) == pytest.approx((b.alpha, b.beta), abs=1e-12)
    traj = ce.simulate(tied, 0.0, 3)
    np.testing.assert_allclose(traj.velocity, ce.simulate(merged, 0.0, 3).velocity, atol=1e-12)
    # the tail's contacts are reported together: all stuck or none
    tail = traj.stuck[:, 1:]
    assert np.all(tail.all(axis=1) | ~tail.any(axis=1))


def test_masses_at_one_position_do_not_creep():
    # two feet at the same place and a third that never moves relative to them: the body stays at rest
    pos = [ce.Fourier(0.5, 0.0, sin=(0.01,)), ce.Fourier(0.5, 0.0, sin=(0.01,)), ce.Fourier(0.5, 0.05, sin=(0.01,))]
    crawler = ce.DiscreteCrawler(masses=(0.1, 0.2, 0.1), friction=ce.dry(0.5), period=0.5, positions=pos)
    traj = ce.simulate(crawler, 0.0, 4)
    assert np.abs(traj.velocity).max() < 1e-13  # round-off of the barycentre frame, not a creep


@pytest.mark.parametrize("env_id", ["crawler_env/DiscreteControl-v0", "crawler_env/DiscreteGait-v0"])
def test_envs_take_actions_with_rigid_links(env_id):
    import gymnasium as gym

    env = gym.make(env_id)
    for seed in range(4):
        env.reset(seed=seed)
        a = np.zeros(env.action_space.shape)
        a[RNG.integers(0, a.size, 2)] = RNG.uniform(-1, 1, 2)
        _, reward, *_ = env.step(a.astype(env.action_space.dtype))
        assert np.isfinite(reward) and reward > -1.0  # a valid gait: not the failure reward


# -- two breakpoints reaching v at once are decided as a pair --------------------------------------------------------


@settings(max_examples=16)
@given(
    mu=st.floats(0.1, 5.0),
    anisotropy=st.floats(0.2, 5.0),
    c=st.sampled_from([0.0, 0.3]),
    mass=st.floats(0.05, 1.0),
    coefficients=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    inner=st.sampled_from([None, 0.5, 0.3]),
    n_steps=st.sampled_from([64, 256, 1000]),
)
def test_mirror_image_contacts_crossing_together_leave_the_barycentre_at_rest(
    mu, anisotropy, c, mass, coefficients, inner, n_steps
):
    # equal masses, each pair's laws mirror images: at v = 0 the slips are opposite and the forces cancel, so v = 0
    # is the motion (unique: monotone friction). Each zero of the shape's rate brings every breakpoint to v = 0 at
    # the same instant (a second pair with a proportional stroke: four at once). Taken one at a time, the first
    # stuck against the others' pre-crossing forces and v left 0 by O(h) (a 0.8 %-of-scale average at 256 steps;
    # found against the implicit-Euler reference of tests/test_reference.py)
    law = ce.FrictionLaw(mu, mu * anisotropy, c, 2 * c)
    a, b, d = (0.02 * x for x in coefficients)
    stroke = ce.Fourier(1.0, 0.0, cos=(a, 0.3 * b), sin=(d + 0.01,))
    if inner is None:
        positions, laws = [stroke, ce.Affine(stroke, -1.0)], [law, law.mirrored()]
    else:
        positions = [stroke, ce.Affine(stroke, inner), ce.Affine(stroke, -inner), ce.Affine(stroke, -1.0)]
        laws = [law, law, law.mirrored(), law.mirrored()]
    crawler = ce.DiscreteCrawler(masses=[mass] * len(laws), friction=laws, period=1.0, positions=positions)
    scale = float(crawler.sample(n_steps).velocity_scale[0])
    rest = ce.poincare(crawler, 0.0, n_steps=n_steps)
    assert abs(rest.v_end[0]) <= 1e-12 * scale and abs(rest.displacement[0]) <= 1e-12 * scale
    lc = ce.limit_cycle(crawler, n_steps=n_steps)
    assert lc.converged and lc.alpha <= 0.0 <= lc.beta
    assert abs(lc.velocity_range[0]) <= 1e-12 * scale or not lc.unique
    # near rest the breakpoints meet a stuck one's line together: the map there against the reference
    starts = np.array([-0.02, 0.02]) * scale
    ref = Reference.chain(crawler, 2000).run(starts)
    fine = ce.poincare(crawler, starts, n_steps=4096)
    np.testing.assert_allclose(fine.v_end, ref.v_end[:, 0], rtol=0, atol=4 * ref.error + 1e-12 * scale)


# -- sticking exactly at the friction limit: verdicts independent of n_steps and of the last bit -------------------


@pytest.mark.parametrize("a,period", [(0.8, 1.0), (0.3, 2.9), (1.37, 0.61), (0.55, 1.9)])
def test_ex_strib_cycles_basins_and_finite_time_for_any_resolution(a, period):
    crawler = ex.ex_strib(a, period)
    for n in (64, 100, 256, 1000):
        lc = ce.limit_cycle(crawler, n_steps=n)
        np.testing.assert_allclose([c.v0 for c in lc.cycles], [-a, 0.0, a], atol=1e-9 * a)
        assert [c.stability for c in lc.cycles] == ["semistable", "stable", "semistable"]
        rep = ce.converge(crawler, a * np.array([-3.0, -1.0, -0.999, 0.5, 0.999, 1.0, 3.0]), lc, n_steps=n)
        np.testing.assert_array_equal(rep.cycle, [0, 0, 1, 1, 1, 2, 2])
        np.testing.assert_array_equal(rep.finite_time, [True, True, False, False, False, True, True])


@pytest.mark.parametrize("a,period", [(0.7, 1.3), (0.45, 0.9), (1.9, 2.2)])
def test_ex_dry_reaches_its_edges_in_finite_time_at_every_resolution(a, period):
    for n in (64, 256, 1000, 1024):
        rep = ce.converge(ex.ex_dry(a, period), [5 * a, -4 * a], n_steps=n)
        assert rep.finite_time.all()
        np.testing.assert_allclose(rep.limit, [a, -a], atol=1e-12)


# -- kinks between grid nodes: piecewise-linear schedules are exact at any n_steps ---------------------------------


def _quick_slow(kink: float, period: float = 0.5) -> ce.DiscreteCrawler:
    stroke = ce.PiecewiseLinear(period, (0.0, kink * period), (0.03, 0.04))
    return ce.DiscreteCrawler(masses=(0.1, 0.1), friction=[ce.anisotropic_dry(0.2, 0.5)] * 2, period=period, links=[stroke])


@pytest.mark.parametrize("kink", [0.25, 0.3, 0.137])
def test_piecewise_linear_stroke_is_exact_at_any_resolution(kink):
    crawler = _quick_slow(kink)
    v = [ce.limit_cycle(crawler, n_steps=n).average_velocity for n in (64, 250, 256, 777)]
    assert abs(v[0]) > 1e-3
    np.testing.assert_allclose(v, v[0], rtol=1e-10)


def test_sums_and_affine_images_keep_their_kinks():
    T = 0.4
    tri = ce.triangle_wave(T, -1.0, 1.0, rise=0.3, phase=0.1)
    link = ce.Sum((ce.Affine(tri, 0.005, 0.03), ce.Affine(ce.trapezoid_wave(T, 0.0, 1.0, 0.2, 0.3, 0.1), 0.004)))
    assert len(link.breakpoints) == 6
    crawler = ce.DiscreteCrawler(masses=(0.1, 0.2), friction=[ce.dry(0.3), ce.anisotropic_dry(0.2, 0.9)], period=T, links=[link])
    v = [ce.limit_cycle(crawler, n_steps=n).average_velocity for n in (90, 256, 1001)]
    np.testing.assert_allclose(v, v[0], rtol=1e-10)


def test_tabulated_gait_does_not_depend_on_the_resolution():
    space = DiscreteGaitSpace()
    action = RNG.uniform(-1, 1, space.dim)
    K = 128
    c = space.to_crawler(action, n_knots=K)
    v = {n: ce.limit_cycle(c, n_steps=n).average_velocity for n in (K, 2 * K, 8 * K)}
    assert v[2 * K] == pytest.approx(v[K], rel=1e-10)  # knots on the grid either way: the same crawler
    assert v[8 * K] == pytest.approx(v[K], rel=1e-4)  # only the grips' linear variation inside a step remains
    smooth = GaitTask(space, n_steps=8 * K).solve(action, strict=True).average_velocity[0]
    assert abs(v[K] - smooth) > 1e-6 * abs(smooth)  # the tabulated crawler is its own crawler, not the smooth gait


# -- Stribeck laws: exact, inside the bounds, compiled ---------------------------------------------------------------


def test_steep_stribeck_drop_stays_inside_the_dissipation_bounds():
    for vs, mu_s in ((5e-5, 0.5), (2e-4, 0.8), (1e-3, 0.35)):
        c = ce.DiscreteCrawler(
            masses=(0.1, 0.1),
            period=0.5,
            links=[ce.Fourier(0.5, 0.03, sin=(0.01,))],
            friction=[ce.stribeck(mu_s, 0.05, vs), ce.dry(0.3)],
        )
        lo, hi = c.sample().dissipation_bounds()
        for v0 in (lo[0], -0.5 * hi[0], 0.0, hi[0]):
            traj = ce.simulate(c, v0, 3)
            assert lo[0] - 1e-12 <= traj.velocity.min() and traj.velocity.max() <= hi[0] + 1e-12
        lc = ce.limit_cycle(c)
        assert lc.converged and lo[0] <= lc.alpha <= lc.beta <= hi[0]


def test_stribeck_poincare_derivative_matches_finite_differences():
    links = [ce.Fourier(0.5, 0.3, sin=(0.2,))]
    for law in (
        ce.stribeck(0.15, 0.05, 0.2),
        ce.FrictionLaw(0.15, 0.15, psi=ce.StribeckTable((-1.0, 0.0, 1.0), (0.1, 0.0, 0.1))),
    ):
        c = ce.DiscreteCrawler(masses=(1.0, 1.0), friction=[law, ce.viscous(0.01)], period=0.5, links=links)
        for v in (-0.05, 0.01, 0.07):
            r = ce.poincare(c, [v - 1e-7, v, v + 1e-7])
            assert r.derivative[1] == pytest.approx((r.v_end[2] - r.v_end[0]) / 2e-7, rel=1e-6)


def test_slowly_contracting_stribeck_gait_inside_its_band_says_so_or_converges_with_the_budget():
    """Phi' = 0.991 at a cycle whose slips cross the Stribeck table: no Newton jump is safe there (g need not be
    monotone), so the true orbits need ~2600 periods. At the default 400 the search says it did not settle
    (it used to jump and report an uncertified cycle); with the budget it converges to the plain map's cycle."""
    c = ce.DiscreteCrawler(
        masses=(1.0, 1.0),
        friction=[ce.stribeck(0.15, 0.05, 0.2), ce.viscous(0.01)],
        period=0.5,
        links=[ce.Fourier(0.5, 0.3, sin=(0.2,))],
    )
    lc = ce.limit_cycle(c)
    assert not lc.converged and not lc.unique and "did not settle" in lc.message
    lc = ce.limit_cycle(c, tol=ce.Tolerances(max_periods=8000))
    assert lc.converged and lc.unique and len(lc.cycles) == 1
    # the cycle is a fixed point: iterating the plain map from it stays there
    rep = ce.converge(c, [lc.alpha], lc, tol=ce.Tolerances(max_periods=20))
    assert rep.converged[0] and rep.limit[0] == pytest.approx(lc.alpha, abs=1e-9)


def test_a_jump_never_passes_over_a_semistable_stribeck_cycle():
    """Found by fuzzing: a Newton jump from the upper bound passed over a cycle the plain orbit reaches in 645
    periods (a semistable one: g <= 0 on both sides, so the landing point's g kept its sign), and the search
    reported [alpha, beta] = [-0.247, -0.205] as converged. Jumps now stop at the edge of the Stribeck band."""
    from crawler_env.schedules import PiecewiseLinear

    T = 0.20241376796752128
    link = PiecewiseLinear(T, (0.052980045857669494, 0.152423681734363), (0.1248674565453524, 0.04951358681967301))
    mu = 0.0023228291911678556
    laws = [
        ce.stribeck(mu, 0.5 * mu, 0.005023913843878175 / 4, c=0.00021420844528078324),
        ce.anisotropic_viscous(0.0015672643592546292, 0.0004701793077763887),
    ]
    crawler = ce.DiscreteCrawler(masses=(0.6132939671990698, 0.29709257535036204), friction=laws, period=T, links=[link])
    lc = ce.limit_cycle(crawler)
    rep = ce.converge(crawler, [lc.bounds[1]], lc, tol=ce.Tolerances(max_periods=2000))
    assert rep.converged[0] and rep.limit[0] > 0.2  # the true orbit from above stops at 0.2388
    assert lc.beta == pytest.approx(rep.limit[0], abs=1e-9)


# -- mirror symmetry with a slope and a load ------------------------------------------------------------------------


@pytest.mark.parametrize("slope,load", [(0.03, 0.0), (-0.02, 0.05), (0.0, ce.Fourier(0.5, 0.01, sin=(0.02,)))])
def test_mirrored_crawler_negates_the_velocity_with_gravity_and_load(slope, load):
    c = ex.default_crawler()
    crawler = dataclasses.replace(c, slope=slope, load=load)
    fwd, back = ce.limit_cycle(crawler), ce.limit_cycle(crawler.mirrored())
    assert abs(fwd.average_velocity) > 1e-4
    assert back.average_velocity == pytest.approx(-fwd.average_velocity, rel=1e-9)


# -- a continuous ramp end is not a jump: round-off there must not stick the body ----------------------------------


@pytest.mark.parametrize("cells,middle_mu,a,period", [(96, 0.2, 1.0, 1.0), (144, 0.5, 0.8, 1.3), (24, 0.35, 1.2, 0.7)])
def test_body_with_positive_friction_contracts_at_the_paper_rate_for_any_cell_count(cells, middle_mu, a, period):
    lc = ce.limit_cycle(ex.body_dry(a=a, period=period, middle_mu=middle_mu, cells=cells))
    assert lc.unique
    assert lc.alpha == pytest.approx(0.0, abs=1e-12)
    assert lc.derivative == pytest.approx(np.exp(-middle_mu * period / a), rel=1e-9)


@pytest.mark.parametrize("slope,c", [(-0.02, 0.05), (-0.04, 0.05), (-0.03, 0.12)])
def test_slowly_contracting_stribeck_cycle_far_from_rest_converges_at_the_defaults(slope, c):
    # downhill, a cycle of several m/s with Phi' ~ 0.97 there: the plain orbit from v_- needs ~900 periods
    links = [ce.Fourier(0.5, 0.1, sin=(0.05,))]
    laws = [ce.stribeck(0.2, 0.05, 0.005, c=0.03), ce.viscous(c)]
    crawler = ce.DiscreteCrawler(masses=(0.6, 0.9), friction=laws, period=0.5, links=links, slope=slope)
    lc = ce.limit_cycle(crawler)
    assert lc.converged and len(lc.cycles) == 1 and 0.9 < lc.derivative < 1.0
    rep = ce.converge(crawler, list(lc.bounds), lc, tol=ce.Tolerances(max_periods=5000))
    assert rep.all_converged and rep.periods.max() > 400  # what the search would have needed without jumps
    np.testing.assert_allclose(rep.limit, lc.alpha, atol=1e-8)


# -- crawlers whose samples differ in structure are solved group by group, in order --------------------------------


def test_limit_cycles_of_crawlers_of_different_structure_keep_their_order():
    # two kinks a hair apart take one node and add another (N + 1 steps); a body has other arrays
    close = ce.PiecewiseLinear(0.8, (0.0, 0.25, 0.2502, 0.5), (0.03, 0.04, 0.0405, 0.035))
    kinked = ce.DiscreteCrawler(masses=(0.2, 0.1), friction=ce.anisotropic_dry(0.3, 0.6), period=0.8, links=[close])
    smooth = ce.DiscreteCrawler(
        masses=(0.2, 0.1), friction=ce.anisotropic_dry(0.3, 0.6), period=0.8, links=[ce.Fourier(0.8, 0.035, sin=(0.006,))]
    )
    body = ex.body_dry(a=0.9, period=0.8, middle_mu=0.3, cells=12)
    crawlers = [smooth, kinked, body, kinked, smooth]
    assert kinked.sample(96).n_steps != smooth.sample(96).n_steps
    batch = ce.limit_cycles(crawlers, n_steps=96)
    for g, c in enumerate(crawlers):
        one = ce.limit_cycle(c, n_steps=96)
        assert batch[g].average_velocity == pytest.approx(one.average_velocity, rel=1e-12, abs=1e-15)
        assert batch[g].unique == one.unique and batch.n_steps[g] == c.sample(96).n_steps


# -- the batch kernel uses every thread; results do not depend on how many -----------------------------------


def test_batched_limit_cycles_are_bit_identical_for_any_thread_count():
    space = DiscreteGaitSpace()
    sampled = space.sample(np.random.default_rng(11).uniform(-1, 1, (37, space.dim)), n_steps=128)

    def solve():
        r = ce.limit_cycles(sampled, 128, from_rest=False)
        return np.stack([r.alpha, r.beta, r.average_velocity, r.derivative, r.periods])

    runs = on_every_thread_count(solve)
    for r in runs:
        np.testing.assert_array_equal(r, runs[0])


@pytest.mark.parametrize("kwargs", [{}, {"waveform": "piecewise_linear", "knots": 5, "n_masses": 4}])
def test_gait_sampling_and_bounds_are_bit_identical_for_any_thread_count(kwargs):
    # the compiled sampler and summarize run in blocks on the thread pool: no block may change a bit
    space = DiscreteGaitSpace(**kwargs)
    rng = np.random.default_rng(12)
    actions = rng.uniform(-1.2, 1.2, (83, space.dim))
    contexts = np.column_stack([rng.uniform(-0.1, 0.1, 83), rng.uniform(0.7, 1.3, 83), rng.uniform(0.8, 1.2, 83)])

    def sample():
        s = space.sample(actions, contexts, 96)
        return [s.z, s.w, s.mu_plus, s.mu_minus, *s.dissipation_bounds(False), s.velocity_scale]

    runs = on_every_thread_count(sample)
    for run in runs[1:]:
        for a, b in zip(run, runs[0]):
            np.testing.assert_array_equal(a, b)
    # and each gait alone gives the same bits as in the batch
    one = space.sample(actions[40], contexts[40], 96)
    np.testing.assert_array_equal(one.w[0], runs[0][1][40])


def test_a_block_that_raises_raises_in_the_caller():
    from crawler_env._threads import run_blocks

    def kernel(start, stop, out):
        out[start:stop] = 1.0
        if start > 0:
            raise ValueError(f"block {start} failed")

    import numba

    before = numba.get_num_threads()
    out = np.zeros(64)
    try:
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        if numba.get_num_threads() < 2:
            pytest.skip("one thread: blocks run on the caller")
        with pytest.raises(ValueError, match="block 32 failed"):
            run_blocks(kernel, 64, (out,))
    finally:
        numba.set_num_threads(before)
    assert np.all(out == 1.0)  # every block ran to its end before the error came back


def test_the_caller_takes_blocks_and_an_interrupt_stops_the_rest():
    # the caller is one of the threads (a small batch's blocks need no worker woken first); Ctrl-C in the
    # caller's block goes up once the blocks already running end, and no other block starts
    import threading
    import time

    import numba

    from crawler_env._threads import run_blocks

    before = numba.get_num_threads()
    ran = []

    def kernel(start, stop, out):
        ran.append((start, threading.current_thread() is threading.main_thread()))
        time.sleep(0.02)  # (releases the GIL, as a nogil kernel does)
        out[start:stop] += 1.0

    def interrupted(start, stop, out):
        ran.append(start)
        if threading.current_thread() is threading.main_thread():
            raise KeyboardInterrupt
        time.sleep(0.05)

    try:
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        if numba.get_num_threads() < 2:
            pytest.skip("one thread: blocks run on the caller")
        out = np.zeros(80)
        run_blocks(kernel, 80, (out,), per_thread=4)
        assert np.all(out == 1.0)  # each of the 8 blocks once
        assert sorted(start for start, _ in ran) == [0, 10, 20, 30, 40, 50, 60, 70]
        assert any(caller for _, caller in ran) and not all(caller for _, caller in ran)  # both threads took blocks
        ran.clear()
        with pytest.raises(KeyboardInterrupt):
            run_blocks(interrupted, 80, (out,), per_thread=4)
        assert 1 <= len(ran) <= 3  # the caller's block and the worker's one in flight, of 8
    finally:
        numba.set_num_threads(before)


def test_a_batch_of_many_chunks_gives_the_bits_of_one_thread():
    # past CHUNK gaits each chunk's pipeline runs whole on one thread (run_tasks): order and bits must not move,
    # nor a borderline verdict's re-check on a finer sampling

    from crawler_env.tasks import CHUNK

    space = DiscreteGaitSpace()
    rng = np.random.default_rng(21)
    B = 2 * CHUNK + 37
    actions = rng.uniform(-1, 1, (B, space.dim))
    contexts = np.column_stack([rng.uniform(0, 0.15, B), rng.uniform(0.7, 1.3, B), rng.uniform(0.8, 1.2, B)])
    task = GaitTask(space, n_steps=96)

    def solve():
        r = task.solve(actions, contexts)
        return np.stack([r.alpha, r.beta, r.velocity_low, r.derivative, r.periods, r.n_steps, r.status])

    runs = on_every_thread_count(solve)
    for r in runs:
        np.testing.assert_array_equal(r, runs[0])
    alone = task.solve(actions[CHUNK + 5], contexts[CHUNK + 5])
    assert alone.velocity_low[0] == runs[0][2, CHUNK + 5]


def test_tasks_keep_their_order_and_a_failing_task_raises_after_the_others():
    import threading

    import numba

    from crawler_env._threads import run_blocks, run_tasks, task_rows

    assert task_rows(0, 128) == []
    assert task_rows(100, 128) == [(0, 100)]  # one chunk: its kernels split it among the threads
    before = numba.get_num_threads()
    done, inner = [], []

    def kernel(start, stop, out):
        inner.append((start, stop, threading.current_thread().name))
        out[start:stop] = 1.0

    def task(rows):
        out = np.zeros(rows[1] - rows[0])
        run_blocks(kernel, out.size, (out,), per_thread=4)
        if rows[0] == 128:
            raise ValueError("chunk 128 failed")
        done.append(rows)
        return rows

    try:
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        if numba.get_num_threads() < 2:
            pytest.skip("one thread: tasks run on the caller")
        rows = task_rows(300, 128)
        assert rows == [(0, 128), (128, 256), (256, 300)]
        assert task_rows(200, 128) == [(0, 100), (100, 200)]  # fewer chunks than threads: one per thread
        assert run_tasks(task, [rows[0], rows[2]]) == [rows[0], rows[2]]
        assert all(start == 0 for start, _, _ in inner)  # a task's kernel ran as one block, on the task's thread
        with pytest.raises(ValueError, match="chunk 128 failed"):
            run_tasks(task, rows)
        assert sorted(done[2:]) == [rows[0], rows[2]]  # the others ran to their end
    finally:
        numba.set_num_threads(before)


def test_a_forked_child_solves_on_its_own_pool():
    # a fork (SubprocVecEnv, multiprocessing) copies no threads: the child must not wait on the parent's pool
    import multiprocessing as mp

    import numba

    if "fork" not in mp.get_all_start_methods() or numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs fork and two threads")
    space = DiscreteGaitSpace()
    actions = np.random.default_rng(3).uniform(-1, 1, (40, space.dim))
    expected = GaitTask(space).evaluate(actions).reward  # the parent's pool now exists
    with mp.get_context("fork").Pool(1) as pool:
        got = pool.apply_async(_rewards_in_child, (actions,)).get(timeout=120)
    np.testing.assert_array_equal(got, expected)


def _rewards_in_child(actions):
    import numba

    numba.set_num_threads(2)
    return GaitTask(DiscreteGaitSpace()).evaluate(actions).reward
