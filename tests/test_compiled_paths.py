"""The kernels compile only the paths a batch can take (``Raw.stribeck``, ``Raw.general``): a dry chain
never waits for the Stribeck or the general path to compile, each kernel compiles once (not once per literal
argument), and the markers never send a gait down a path too lean for it."""

import os
import subprocess
import sys

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

from crawler_env import _kernels as K
from crawler_env.sampled import build_sampled

KINDS = ("dry", "dry_viscous", "viscous", "anisotropic_viscous", "frictionless")


def _coefficients(kind: str, rng: np.random.Generator, shape: tuple) -> tuple:
    mu_p, mu_m = rng.uniform(0.1, 1.0, shape), rng.uniform(0.1, 1.0, shape)
    c = rng.uniform(0.1, 2.0, shape)
    zero = np.zeros(shape)
    return {
        "dry": (mu_p, mu_m, zero, zero),
        "dry_viscous": (mu_p, mu_m, c, c),
        "viscous": (zero, zero, c, c),
        "anisotropic_viscous": (zero, zero, c, 2.0 * c),
        "frictionless": (zero, zero, zero, zero),
    }[kind]


def _batch(seed: int, n_contacts: int, kinds: list, tied: bool):
    """Two gaits of n_contacts contacts, each contact's law on each step drawn from ``kinds``; with
    ``tied``, the last two contacts move as one (their friction merges on every step)."""
    rng = np.random.default_rng(seed)
    G, N, P = 2, 10, n_contacts
    t = np.linspace(0.0, 1.0, N + 1)
    phase = rng.uniform(0, 2 * np.pi, (G, 1, P))
    z = 0.01 * np.sin(2 * np.pi * t[None, :, None] + phase) + np.linspace(-0.03, 0.03, P)
    if tied:
        z[:, :, -1] = z[:, :, -2]
    z -= z.mean(axis=2, keepdims=True)
    law = rng.integers(0, len(kinds), (G, N, P))
    arrays = [np.zeros((G, N, P)) for _ in range(4)]
    for j, kind in enumerate(kinds):
        for a, value in zip(arrays, _coefficients(kind, rng, (G, N, P))):
            a[law == j] = value[law == j]
    load = rng.uniform(-0.2, 0.2, (G, N))
    return build_sampled(np.full(G, 1.0), np.full(G, 0.3), load, z, *arrays)


@given(
    seed=st.integers(0, 2**32 - 1),
    n_contacts=st.integers(2, 4),
    kinds=st.lists(st.sampled_from(KINDS), min_size=1, max_size=3, unique=True),
    tied=st.booleans(),
)
def test_a_batch_marked_plain_is_plain_and_the_markers_do_not_change_results(seed, n_contacts, kinds, tied):
    sampled = _batch(seed, n_contacts, kinds, tied)
    raw = sampled.raw()
    assert raw.stribeck is None  # no Stribeck table here
    tables = K.build_tables(raw)
    P, R = n_contacts, 0
    plain_rows = tables.table[:, :, K._col(P, R, K._PLAIN)] != 0.0
    if raw.general is None:
        assert plain_rows.all(), "a batch marked plain has a gait that needs the general path"
    assert (raw.general is None) == (set(kinds) <= {"dry", "dry_viscous", "frictionless"})
    # the markers only decide what is compiled: the full-featured build gives the same bits
    full = K.build_tables(raw._replace(general=True, stribeck=True))
    gait = np.repeat(np.arange(2), 5)
    v0 = np.tile(np.linspace(-0.3, 0.3, 5), 2)
    lean = K.period_map_batch(gait, v0, tables)
    rich = K.period_map_batch(gait, v0, full)
    for a, b in zip(lean, rich):
        np.testing.assert_array_equal(a, b)


def test_a_dry_chain_compiles_neither_the_stribeck_nor_the_general_path_and_each_kernel_once(tmp_path):
    # an empty cache: a kernel loaded from the cache brings its callees' code without compiling them,
    # so only a fresh compile shows which paths a dry chain's integration needs
    code = """
import numpy as np
import crawler_env as ce
from numba.core import types
from numba.core.registry import CPUDispatcher
from crawler_env import _kernels as K, examples as ex
tables = ex.default_crawler().sample(32).tables
K.period_map_batch(np.zeros(3, dtype=np.int64), np.array([-0.1, 0.0, 0.1]), tables)
ce.limit_cycle(ex.default_crawler())  # the certified search, its bounds and the cycle's profile
print(len(K._step.signatures), len(K._psi_terms.signatures), len(K._ramp_ends.signatures))
kernels = {n: d for n, d in vars(K).items() if isinstance(d, CPUDispatcher)}
twice = sorted(n for n, d in kernels.items() if len(d.signatures) > 1)
literal = sorted(n for n, d in kernels.items() for sig in d.signatures if any(isinstance(a, types.Literal) for a in sig))
print(sum(len(d.signatures) > 0 for d in kernels.values()), twice, literal)
"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr
    paths, once = out.stdout.splitlines()
    assert paths.split() == ["1", "0", "0"]  # one _step: the plain chain's
    # every kernel compiled once: no version per literal argument (a side +1 / -1, one period, a flag),
    # which cost a fifth of the cold start; the count shows the check saw the compiled kernels
    compiled, rest = once.split(" ", 1)
    assert int(compiled) >= 20
    assert rest == "[] []"


def test_a_borrowed_view_reads_and_writes_the_array_it_borrows():
    # the hot loops read their tables through views without a reference count (K.borrowed): the same memory
    from numba import njit

    @njit
    def through_view(a, b):
        v = K.borrowed(a)
        w = K.borrowed(b)
        total = 0.0
        for i in range(v.shape[0]):
            for j in range(v.shape[1]):
                total += v[i, j]
                w[i, j] = 2.0 * v[i, j]
        return total

    a = np.arange(12.0).reshape(3, 4)
    b = np.zeros((3, 4))
    assert through_view(a, b) == a.sum()
    np.testing.assert_array_equal(b, 2.0 * a)
    assert K.borrowed(a) is a  # the Python tier runs the kernels with the arrays themselves

    @njit
    def through_tuple(scratch):  # a NamedTuple of arrays (the ramp scratch, the Stribeck data): each field a view
        view = K.borrowed(scratch)
        view.order[0] = 7
        return view.end_u.sum(), view.bounds.shape[0]

    scratch = K.RampScratch(
        np.arange(4.0), np.zeros(4), np.zeros(4), np.zeros(4, np.int64), np.zeros(4, np.int64), np.zeros(5, np.int64)
    )
    assert through_tuple(scratch) == (6.0, 5)
    assert scratch.order[0] == 7


finite = {"allow_nan": False, "allow_infinity": False}


@given(
    st.floats(-1e300, 1e300, **finite),
    st.floats(-1e300, 1e300, **finite),
    st.floats(-1e300, 1e300, **finite),
    st.floats(1e-300, 1e300, **finite),
    st.floats(0.25, 3.0, **finite),
    st.booleans(),
    st.booleans(),
)
@example(-1.0, 1.0, 0.0, 1.0, 0.95, True, False)  # inside the step, within the shortcut's margin
@example(-1.0, 1.0, 0.0, 1.0, 1.0, True, False)  # the root at the step's end
@example(-1.0, 0.7, 0.3, 0.1, 1.0000000000000002, True, False)  # one ulp beyond it
@example(-1.0, 1.0, 0.0, 1.0, 2.0, True, False)  # at the shortcut's threshold
@example(-1.667611133315963, 3.1713945680336613, 0.0, 0.5258289681532502, 1.0, False, False)  # |fc| > tmax |rate|, t = tmax
def test_a_dry_contacts_root_is_the_quotient_bit_for_bit(fc, g, sig, tmax, near, at_the_reach, on):
    # a linear slip's root is turned down without its division where the quotient must land beyond
    # tmax (twice the reach short of zero): the same times as the plain quotient, at every scale, the
    # subnormal included, and right at the reach (t = tmax within rounding), in the scan and in _next_root
    def quotient(fc, rate, tmax, on):
        if on or rate == 0.0:
            return np.inf
        t = -fc / rate
        return t if 0.0 < t <= tmax else np.inf

    if at_the_reach and g + sig != 0.0:
        fc = -(g + sig) * tmax * near  # around the reach and its double, where the shortcut decides
    for scale in (1.0, 1e-300):  # rates and slips down to subnormal
        f, r, s = fc * scale, g * scale, sig * scale
        expected = quotient(f, r + s, tmax, on)
        assert K._contact_root(f, r, 0.0, 0.0, s, tmax, on) == expected
        assert K._next_root(f, r, 0.0, 0.0, s, tmax, on) == expected
