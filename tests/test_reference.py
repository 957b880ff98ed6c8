"""The solver against an independent integrator: implicit Euler on the inclusion (``reference_solver.py``).

The reference shares no code, table or event logic with the kernels; it is first order, so every
comparison allows a few times its own error scale (``Run.error``: a step's largest change of velocity plus
the change of the results on steps twice as long), and a cycle's period what the reference's own period does
when its start moves by the error of the starts (``_start_spread``: large only where the motion is unstable).
``HYPOTHESIS_PROFILE=explore python -m pytest tests/test_reference.py`` searches further than CI's profile.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gait_keywords import draw_task
from hypothesis import assume, given, note, settings
from hypothesis import strategies as st
from reference_solver import Reference

import crawler_env as ce
from crawler_env.envs import ENV_IDS
from crawler_env.schedules import Clipped

finite = dict(allow_nan=False, allow_infinity=False)
SLACK = 4.0  # the comparisons' allowance, in the reference's own error scale


@st.composite
def shapes(draw, period: float, mean: float):
    kind = draw(st.sampled_from(["constant", "fourier", "triangle", "knots"]))
    amp = draw(st.floats(0.1, 0.7, **finite)) * mean
    if kind == "constant":
        return mean
    if kind == "fourier":
        ph = draw(st.floats(0, 2 * np.pi, **finite))
        return ce.Fourier(period, mean, cos=(amp * np.cos(ph), 0.2 * amp), sin=(amp * np.sin(ph),))
    if kind == "triangle":
        return ce.triangle_wave(period, mean - amp, mean + amp, rise=draw(st.floats(0.1, 0.9)), phase=draw(st.floats(0, 1)))
    times = np.sort(draw(st.lists(st.floats(0, 0.99), min_size=3, max_size=3, unique=True)))
    assume(np.diff(times).min() > 1e-3)
    times = times * period
    values = draw(st.lists(st.floats(-1, 1, **finite), min_size=3, max_size=3))
    return ce.PiecewiseLinear(period, tuple(times), tuple(mean + amp * np.asarray(values)))


@st.composite
def grips(draw, period: float):
    kind = draw(st.sampled_from(["constant", "clipped", "triangle"]))
    if kind == "constant":
        return None
    if kind == "clipped":  # a smooth grip that lifts the foot, its kinks off the grid
        ph = draw(st.floats(0, 2 * np.pi, **finite))
        return Clipped(ce.Fourier(period, 0.5, cos=(0.8 * np.cos(ph),), sin=(0.8 * np.sin(ph),)), 0.0, np.inf)
    return ce.triangle_wave(period, 0.0, 1.0, rise=draw(st.floats(0.2, 0.8)), phase=draw(st.floats(0, 1)))


@st.composite
def laws(draw, period: float, weight: float):
    kind = draw(st.sampled_from(["dry", "anisotropic_dry", "viscous", "bingham", "anisotropic_viscous", "stribeck", "none"]))
    mu, mu2 = (weight * draw(st.floats(0.1, 1.0, **finite)) for _ in range(2))
    c = weight * 10 ** draw(st.floats(-1, 1, **finite))
    grip = draw(grips(period))

    def g(x: float):
        return x if grip is None else ce.Affine(grip, x)

    if kind == "dry":
        return ce.dry(g(mu))
    if kind == "anisotropic_dry":
        return ce.anisotropic_dry(g(mu), g(mu2))
    if kind == "viscous":
        return ce.viscous(g(c))
    if kind == "bingham":
        return ce.bingham(g(mu), g(c))
    if kind == "anisotropic_viscous":
        return ce.anisotropic_viscous(g(c), g(0.3 * c))
    if kind == "stribeck":
        return ce.stribeck(mu, 0.5 * mu, 10 ** draw(st.floats(-2.5, -1, **finite)), c=0.1 * c)
    return ce.frictionless()


@st.composite
def chains(draw):
    """2-4 masses (a massless foot among them), links or positions, every law with or without a grip
    schedule, slopes, a periodic load, periods over two decades."""
    n = draw(st.integers(2, 4))
    period = 10 ** draw(st.floats(-1.5, 0.5, **finite))
    masses = [draw(st.one_of(st.just(0.0), st.floats(0.05, 0.3, **finite))) for _ in range(n)]
    assume(sum(masses) > 0)
    weight = 9.81 * sum(masses) / n
    friction = [draw(laws(period, weight)) for _ in range(n)]
    slope = draw(st.sampled_from([0.0, draw(st.floats(-0.2, 0.2, **finite))]))
    load = ce.Fourier(period, 0.0, cos=(0.1 * weight,), sin=(0.05 * weight,)) if draw(st.booleans()) else 0.0
    if draw(st.booleans()):
        shape = dict(links=[draw(shapes(period, draw(st.floats(0.02, 0.05)))) for _ in range(n - 1)])
    else:
        shape = dict(positions=[draw(shapes(period, 0.04 * i + 0.01)) for i in range(n)])
    try:
        return ce.DiscreteCrawler(masses=masses, friction=friction, period=period, slope=slope, load=load, **shape)
    except ValueError:  # the friction cannot hold the load
        assume(False)


def _agrees(crawler, ref: Reference, lc: ce.LimitCycle) -> None:
    """The solver's map at 4096 steps against the reference from the cycles' ends and from the dissipation bounds
    (each pair with its own error scale: a fast transient from a far bound must not loosen the cycles' check),
    and the edge cycles are the reference's too: back at their start after a period, at their averages.

    The cycles are compared up to what the reference's period does when its start moves by the error of the
    starts (``_start_spread``): where the motion within the period is unstable, a perturbation grows, and
    neither the solver's start nor the reference's own error at a stick decides the period's displacement."""
    lo, hi = lc.bounds
    for starts in ([lc.alpha, lc.beta], [lo, hi]):
        fine = ce.poincare(crawler, starts, n_steps=4096)
        run = ref.run(starts)
        tol = SLACK * run.error + 1e-12
        spread_v, spread_x = _start_spread(crawler, ref, lc, run) if starts[0] == lc.alpha else (0.0, 0.0)
        np.testing.assert_allclose(run.v_end[:, 0], fine.v_end, rtol=0, atol=tol + spread_v)
        np.testing.assert_allclose(run.displacement, fine.displacement, rtol=0, atol=crawler.period * tol + spread_x)
        if starts[0] == lc.alpha:
            edges = [min(lc.cycles, key=lambda c: c.v0), max(lc.cycles, key=lambda c: c.v0)]
            np.testing.assert_allclose(run.v_end[:, 0], starts, rtol=0, atol=tol + spread_v)
            averages = [c.average_velocity for c in edges]
            np.testing.assert_allclose(run.displacement / crawler.period, averages, rtol=0, atol=tol + spread_x / crawler.period)


def _start_spread(crawler, ref: Reference, lc: ce.LimitCycle, run) -> tuple[float, float]:
    """How far the reference's period end (m/s) and displacement (m) from ``lc``'s edges (``run``) move when each
    start moves either way by the error of the starts: what the solver knows of them (``residual * scale / (1 -
    Phi')``, the order of the distance Newton's stop leaves, ``Tolerances.residual``, plus the edge's change at
    4096 steps) and the reference's own error at an event (``Run.step_change``: a first-order stick leaves the
    velocity that far off, and the motion after it carries that on). Near 0 where the period is well conditioned;
    on a symmetric chain with a Stribeck law's falling branch, whose cycle rests at 0 while a motion 1e-11 m/s
    beside it grows 1e5-fold before the contacts stick again, it is the period's whole displacement."""
    scale = float(crawler.sample().velocity_scale[0])
    fine = ce.limit_cycle(crawler, 4096)
    known = ce.Tolerances().residual * scale / (1.0 - min(lc.derivative, 0.999)) + run.step_change
    edges = np.array([lc.alpha, lc.beta])
    delta = np.abs(edges - [fine.alpha, fine.beta]) + known if fine.converged else np.full(2, known)
    beside = ref.run(np.concatenate([edges - delta, edges + delta]))
    v = np.stack([run.v_end[:, 0], *np.split(beside.v_end[:, 0], 2)])
    x = np.stack([run.displacement, *np.split(beside.displacement, 2)])
    return float(np.max(v.max(axis=0) - v.min(axis=0))), float(np.max(x.max(axis=0) - x.min(axis=0)))


@given(chains())
def test_poincare_map_and_cycles_agree_with_implicit_euler_on_random_chains(crawler):
    lc = ce.limit_cycle(crawler)
    assume(lc.converged)
    _agrees(crawler, Reference.chain(crawler, Reference.steps_for(crawler)), lc)


@st.composite
def bodies(draw):
    """Bodies of 3-24 cells: uniform or graded density, a travelling stretch wave, anisotropic dry friction with or
    without a travelling grip, viscous friction or none, slopes, periods over a decade and a half."""
    period = 10 ** draw(st.floats(-1, 0.5, **finite))
    length = draw(st.floats(0.1, 1.0, **finite))
    amp, waves = draw(st.floats(0.05, 0.6, **finite)), draw(st.floats(-2, 2, **finite))
    phase, depth = draw(st.floats(0, 2 * np.pi, **finite)), draw(st.floats(0, 1, **finite))
    rho = draw(st.floats(0.1, 2.0, **finite))
    density = rho if draw(st.booleans()) else (lambda xi: rho * (0.5 + xi / length))
    weight = rho * ce.GRAVITY
    mu_plus, mu_minus = (weight * draw(st.floats(0.1, 1.0, **finite)) for _ in range(2))
    c = weight * draw(st.sampled_from([0.0, 10 ** draw(st.floats(-1, 1, **finite))]))

    def stretch(t, xi):
        return 1 + amp * np.sin(2 * np.pi * (t / period - waves * xi / length))

    def grip(t, xi):
        return 0.5 * (1 + depth * np.sin(2 * np.pi * (t / period - waves * xi / length) + phase))

    if draw(st.booleans()):
        dry = dict(mu_plus=lambda t, xi: mu_plus * grip(t, xi), mu_minus=lambda t, xi: mu_minus * grip(t, xi))
    else:
        dry = dict(mu_plus=mu_plus, mu_minus=mu_minus)
    slope = draw(st.sampled_from([0.0, draw(st.floats(-0.1, 0.1, **finite))]))
    graded, gripped = callable(density), callable(dry["mu_plus"])
    note(f"body: {period=} {length=} {amp=} {waves=} {phase=} {depth=} {rho=} {graded=} {gripped=} {mu_plus=} {mu_minus=} {c=}")
    try:
        return ce.ContinuousCrawler(
            body=(0.0, length),
            density=density,
            stretch=stretch,
            period=period,
            c_plus=c,
            c_minus=0.5 * c,
            slope=slope,
            cells=draw(st.integers(3, 24)),
            **dry,
        )
    except ValueError:  # the friction cannot hold the load
        assume(False)


@given(bodies())
def test_poincare_map_and_cycles_agree_with_implicit_euler_on_random_bodies(body):
    # the kernels track each cell's ramp and its ends as events; the reference writes the cell's force as
    # its forward and backward shares (a first try lumped a cell on points: its staircase cannot resolve a
    # velocity finer than a cell's slip span over the points per cell, 10x the solver's answer on one body)
    lc = ce.limit_cycle(body)
    assume(lc.converged)
    _agrees(body, Reference.body(body, 2000), lc)


def _task_and_gaits(env_id: str, seed: int, n: int = 2):
    env = gym.make(env_id, slope_range=(0.0, 0.15), friction_scale_range=(0.7, 1.3), mass_scale_range=(0.8, 1.2))
    task = env.unwrapped.task
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (n, task.dim))
    return task, actions, np.array([task.ranges.draw(rng) for _ in range(n)])


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_rewards_what_implicit_euler_integrates_and_converges_to(env_id, seed):
    # the env's reward (guaranteed average velocity of the gait's cycles) against the reference's average over
    # the solver's lowest cycle, and the reference's motions from both dissipation bounds end on the solver's
    # attractor: "one cycle from every state" checked by an integrator that has no search and no verdict
    task, actions, contexts = _task_and_gaits(env_id, seed)
    result = task.evaluate(actions, contexts)
    for a, c, low, valid in zip(actions, contexts, result.velocity_low, result.valid):
        crawler = task.space.crawler(a, c)
        lc = ce.limit_cycle(crawler, task.n_steps)
        assert bool(valid) == lc.converged
        if not valid:
            continue
        ref = Reference.of(crawler)
        lo, hi = lc.bounds
        cycle = ref.run([lc.alpha])  # each set of starts within its own error scale, as in _agrees
        tol = SLACK * cycle.error
        assert abs(cycle.v_end[0, 0] - lc.alpha) <= tol
        assert abs(cycle.displacement[0] / crawler.period - low) <= tol
        far = ref.run([lo, hi], 4)
        tol = SLACK * far.error
        assert np.all(far.v_end[:, -1] >= lc.alpha - tol) and np.all(far.v_end[:, -1] <= lc.beta + tol)
        assert np.all(np.abs(far.v_end[:, -1] - far.v_end[:, -2]) <= tol)  # settled: the claim is tested


@pytest.mark.parametrize("env_id", ENV_IDS)
@settings(max_examples=6)
@given(data=st.data())
def test_every_env_gait_space_builds_crawlers_implicit_euler_agrees_with(env_id, data):
    # gait spaces away from the defaults (5 masses, knots, feet lifted to zero grip, 2-30 cells, long and short
    # periods): the crawler a gait decodes to, solved at 4096 steps, against the reference (the env scores
    # that crawler at its own n_steps bit for bit: tests/test_tasks.py)
    task, rng = draw_task(data, env_id, (0.0, 0.1))
    action = rng.uniform(-1.0, 1.0, task.dim)
    try:
        crawler = task.space.crawler(action, task.ranges.draw(rng))
    except ValueError:  # no attractor: the friction cannot hold the load (the env scores the failure reward)
        assume(False)
    lc = ce.limit_cycle(crawler, 4096)
    assume(lc.converged)
    _agrees(crawler, Reference.of(crawler), lc)


def test_the_reference_sees_a_wrong_law():
    # the comparisons can fail: the default crawler with its anisotropy swapped moves the other way, and the
    # reference of the true crawler tells it from the solver's map of the swapped one
    from crawler_env import examples as ex

    crawler = ex.default_crawler()
    swapped = ce.DiscreteCrawler(
        masses=crawler.masses, friction=[f.mirrored() for f in crawler.friction], period=crawler.period, links=crawler.links
    )
    lc = ce.limit_cycle(crawler)
    run = Reference.chain(crawler, 2000).run([lc.alpha])
    assert abs(run.displacement[0] / crawler.period - lc.average_velocity) <= SLACK * run.error
    wrong = ce.limit_cycle(swapped)
    assert abs(wrong.average_velocity - lc.average_velocity) > 50 * SLACK * run.error


@pytest.mark.parametrize("seed", [0, 3])
def test_the_closed_loop_env_steps_as_implicit_euler_integrates_each_period(seed):
    # DiscreteControl-v0 through its public API: every step is one period of the chosen gait from the velocity
    # the last one left, on the episode's context
    env = gym.make("crawler_env/DiscreteControl-v0", slope_range=(0.0, 0.15), friction_scale_range=(0.7, 1.3))
    _, info = env.reset(seed=seed)
    task, context = env.unwrapped.task, env.unwrapped.context
    rng = np.random.default_rng(seed)
    v = info["velocity"]
    for _ in range(4):
        action = rng.uniform(-1.0, 1.0, task.dim).astype(np.float32)
        _, reward, _, _, info = env.step(action)
        run = Reference.chain(task.space.crawler(action, context), 2000).run([v])
        tol = SLACK * run.error
        assert info["valid"]
        assert abs(info["velocity"] - run.v_end[0, 0]) <= tol
        assert abs(info["average_velocity"] - run.displacement[0] / task.space.period) <= tol
        assert reward == pytest.approx(info["average_velocity"] / task.space.velocity_unit)
        v = info["velocity"]
