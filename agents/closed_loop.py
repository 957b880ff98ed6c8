"""The closed-loop convergence check: does a feedback policy reach the same periodic regime from every state?

On ``DiscreteControl-v0`` a policy picks the gait of every actuation period from what it observes
(the velocity at the period's start and the context). Held fixed, a gait converges to its limit
cycle (the open-loop check, ``agents.convergence``); in closed loop the sequence of velocities at
period starts may instead settle into a cycle of several periods, or into different regimes from
different states. This check runs the loop from initial velocities over and beyond the attractor
of the gait the policy picks at rest and reports, for each run, the regime it settles into (its
length in actuation periods, its velocities at period starts, its asymptotic average velocity) and
after how many periods; "converges regardless of the initial state" means what it means in open
loop: every run reaches one and the same regime.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClosedLoopCheck:
    """Where the closed loop goes from each initial velocity.

    Attributes:
        v0: initial velocities, m/s, shape (m,).
        velocities: velocity at each period start, m/s, shape (m, periods + 1).
        averages: each period's average velocity, m/s, shape (m, periods).
        regime_length: the regime's length in actuation periods (0: no periodic regime found), shape (m,).
        settled_after: periods before the regime began (-1 where none), shape (m,).
        average_velocity: each run's asymptotic average velocity (its regime's mean), m/s, shape (m,).
        regimes: index of each run's regime among the distinct ones found (-1 where none), shape (m,).
        converges_regardless: every run settled, into one and the same regime.
        verdict: the same in words.
    """

    v0: np.ndarray
    velocities: np.ndarray
    averages: np.ndarray
    regime_length: np.ndarray
    settled_after: np.ndarray
    average_velocity: np.ndarray
    regimes: np.ndarray
    converges_regardless: bool
    verdict: str

    def to_dict(self) -> dict:
        """The check as JSON-ready values (arrays as lists)."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


def _regime(v: np.ndarray, tol: float, max_length: int) -> tuple[int, int]:
    """(length, start) of the periodic regime the tail of v settles into, or (0, -1)."""
    tail = v.size // 2
    for p in range(1, max_length + 1):
        if np.all(np.abs(v[-tail:] - v[-tail - p : v.size - p]) <= tol):
            start = v.size - tail - p
            while start > 0 and abs(v[start - 1] - v[start - 1 + p]) <= tol:
                start -= 1
            return p, start
    return 0, -1


def _same(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Two regimes (their velocities over one cycle) are one: equal up to where the cycle starts."""
    return a.size == b.size and any(np.all(np.abs(np.roll(a, s) - b) <= tol) for s in range(a.size))


def closed_loop_check(
    policy,
    task,
    context: np.ndarray,
    n_states: int = 21,
    spread: float = 3.0,
    periods: int = 200,
    max_length: int = 8,
    tol: float = 1e-6,
) -> ClosedLoopCheck:
    """Run ``policy`` in closed loop on ``task`` from ``n_states`` initial velocities.

    Args:
        policy: anything with SB3's ``predict(obs, deterministic=True)``; its observation is
            ``[v / velocity_unit, slope, friction_scale, mass_scale]`` (``DiscreteControl-v0``'s).
        task: the env's ``GaitTask`` (``env.unwrapped.task``).
        context: ``[slope, friction_scale, mass_scale]`` of the runs, shape (3,).
        n_states, spread: initial velocities cover rest and the attractor of the gait picked at rest,
            widened ``spread`` times that span (at least the velocity scale) on each side.
        periods: actuation periods per run.
        max_length: the longest regime (in periods) looked for.
        tol: agreement tolerance relative to ``velocity_unit``.
    """
    unit = task.space.velocity_unit
    ctx = np.asarray(context, dtype=float)

    def act(v: np.ndarray) -> np.ndarray:
        obs = np.column_stack([v / unit, np.tile(ctx, (v.size, 1))]).astype(np.float32)
        action, _ = policy.predict(obs, deterministic=True)
        return np.asarray(action, dtype=float).reshape(v.size, -1)

    rest = task.solve(act(np.zeros(1)), ctx)[0]
    lo, hi = (rest.alpha, rest.beta) if rest.converged else (-unit, unit)
    lo, hi = min(lo, 0.0), max(hi, 0.0)  # rest and both directions of motion are always covered
    span = max(hi - lo, unit)
    v0 = np.linspace(lo - spread * span, hi + spread * span, n_states)
    vel, avg = _closed_loop_runs(act, task, ctx, v0, periods)
    length, start, mean, regimes, found = _regimes(vel, avg, tol * unit, max_length)
    m = v0.size
    settled = bool(np.all(length > 0))
    regardless = settled and found == 1
    if regardless:
        verdict = (
            f"one regime from every initial state: {int(length[0])} period(s) long, "
            f"{1e3 * float(np.nanmean(mean)):.3f} mm/s, reached within {int(start.max())} periods"
        )
    elif settled:
        verdict = f"depends on the initial state: {found} different regimes from {m} initial velocities"
    else:
        verdict = f"no periodic regime within {periods} periods from {int(np.sum(length == 0))} of {m} initial velocities"
    return ClosedLoopCheck(v0, vel, avg, length, start, mean, regimes, regardless, verdict)


def _closed_loop_runs(act, task, ctx: np.ndarray, v0: np.ndarray, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """Velocities at each period's start (m, periods + 1) and average velocities per period (m, periods)
    of the closed loop from every v0: the policy ``act`` picks each period's gait from v."""
    m = v0.size
    vel = np.empty((m, periods + 1))
    avg = np.full((m, periods), np.nan)
    vel[:, 0] = v0
    for p in range(periods):
        actions = act(vel[:, p])
        for j in range(m):
            r = task.period(actions[j], ctx, float(vel[j, p]))
            vel[j, p + 1], avg[j, p] = r.v_end, r.average_velocity
    return vel, avg


def _regimes(vel: np.ndarray, avg: np.ndarray, eps: float, max_length: int):
    """Each run's periodic regime: (length, start, mean velocity, index of its regime among the distinct
    ones, per run; how many distinct regimes). A run held still by a gait without attractor has none."""
    m, periods = avg.shape
    length = np.zeros(m, dtype=np.int64)
    start = np.full(m, -1, dtype=np.int64)
    mean = np.full(m, np.nan)
    regimes = np.full(m, -1, dtype=np.int64)
    found: list[np.ndarray] = []
    for j in range(m):
        if not np.all(np.isfinite(vel[j])):
            continue
        length[j], start[j] = _regime(vel[j], eps, max_length)
        if length[j] and not np.all(np.isfinite(avg[j, periods - length[j] :])):
            length[j], start[j] = 0, -1  # held still by a gait without attractor: no regime of the crawler
        if length[j]:
            cycle = vel[j, periods - length[j] : periods]
            mean[j] = avg[j, periods - length[j] : periods].mean()
            k = next((i for i, c in enumerate(found) if _same(c, cycle, eps)), -1)
            if k < 0:
                found.append(cycle)
                k = len(found) - 1
            regimes[j] = k
    return length, start, mean, regimes, len(found)
