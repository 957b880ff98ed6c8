"""Gait tasks: the one door from environments and agents to the physics.

A ``GaitTask`` holds a gait space (``DiscreteGaitSpace``, ``BodyGaitSpace``: anything that follows
the ``GaitSpace`` protocol), the context ranges of its terrain and body randomisation, and its
reward settings. It validates actions and contexts once, solves a whole batch of gaits in one
compiled call (``solve``), and returns every reward term (``evaluate``); ``period`` runs one
actuation period from a given velocity (the closed loop). Every env of ``crawler_env.envs`` is a
thin shell over one task (``env.unwrapped.task``), and agents reach the physics only through it,
as Gymnasium's ``MujocoEnv.do_simulation`` is the door to MuJoCo. Nothing here imports gymnasium.

    schedules, friction -> models -> sampled -> _kernels -> solver, limit_cycle
        -> gaits (DiscreteGaitSpace), body_gaits (BodyGaitSpace) -> tasks (GaitTask) -> envs -> agents
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np

from . import validation as check
from ._threads import run_tasks, task_rows
from .limit_cycle import LimitCycleBatch, Tolerances, converge, limit_cycles
from .models import DEFAULT_STEPS
from .sampled import SampledCrawler
from .solver import poincare_pairs

__all__ = ["GaitSpace", "ContextRanges", "GaitTask", "TaskResult", "PeriodResult", "REWARD_MODES", "CHUNK"]

REWARD_MODES = ("guaranteed", "from_state")

CHUNK = 128
"""Most gaits sampled and solved together by ``GaitTask.solve``: their arrays stay in cache (a batch of
more runs its chunks on every thread at once, ``_threads.run_tasks``)."""


@runtime_checkable
class GaitSpace(Protocol):
    """What a task needs of a gait parameterisation: actions in ``[-1, 1]^dim`` -> crawlers.

    A space may also have ``solve_certified(actions (B, dim), contexts (B, 3), n_steps, tol)``, checked
    arguments, returning the ``LimitCycleBatch`` that ``sample`` and ``limit_cycles`` give the gaits whose
    search it certified and a mask of them, or None where it cannot (``DiscreteGaitSpace.solve_certified``):
    a task solves its gaits through it first, and the others the ordinary way.
    """

    period: float

    @property
    def dim(self) -> int:
        """Length of an action vector."""
        ...

    @property
    def velocity_unit(self) -> float:
        """Scale of the gait velocities (m/s), used to normalise rewards."""
        ...

    @property
    def max_shape_speed(self) -> float:
        """A bound on the slip offsets' speed ``max |w|`` over every gait (m/s): no limit cycle of a
        crawler with dry friction is faster on average, which places the default failure reward."""
        ...

    @property
    def max_actuation_cost(self) -> float:
        """A bound on ``actuation_cost`` over every gait."""
        ...

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """Actions (B, dim) or (dim,) validated (finite) and clipped to the box: (B, dim)."""
        ...

    def decode(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS):
        """The schedules of each action on the solver grid (for reports, ``to_dict`` for JSON)."""
        ...

    def sample(
        self, actions: np.ndarray, context: np.ndarray | None = None, n_steps: int = DEFAULT_STEPS, validate: bool = True
    ) -> SampledCrawler:
        """The crawlers of these actions in these contexts as one solver batch. ``validate=False``: the
        actions (B, dim), contexts (B, 3) and ``n_steps`` are already checked (``check_actions``,
        ``GaitTask.contexts``), so they are used as they are."""
        ...

    def actuation_cost(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> np.ndarray:
        """A dimensionless actuation effort per action, shape (B,)."""
        ...


@dataclass(frozen=True)
class ContextRanges:
    """Ranges that context randomisation draws a context ``[slope, friction_scale, mass_scale]`` from.

    Attributes:
        slope: (low, high) ground inclination, rad, inside (-pi/2, pi/2) (positive: uphill).
        friction_scale: (low, high) factor on every friction coefficient, positive.
        mass_scale: (low, high) factor on every mass, positive.
    """

    slope: tuple[float, float] = (0.0, 0.0)
    friction_scale: tuple[float, float] = (1.0, 1.0)
    mass_scale: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            pair = check.finite_array(f.name + "_range", getattr(self, f.name))
            if pair.shape != (2,) or pair[0] > pair[1]:
                raise ValueError(f"{f.name}_range must be a (low, high) pair with low <= high, got {getattr(self, f.name)!r}")
            object.__setattr__(self, f.name, (float(pair[0]), float(pair[1])))
        check.contexts(self.array.T, 2)  # both ends are valid contexts
        if self.friction_scale[0] <= 0:
            raise ValueError("friction_scale_range must be positive")

    @property
    def array(self) -> np.ndarray:
        """The ranges as rows (low, high), shape (3, 2)."""
        return np.array([self.slope, self.friction_scale, self.mass_scale])

    @property
    def nominal(self) -> np.ndarray:
        """The middle of the ranges, shape (3,): the context of a deterministic evaluation."""
        return self.array.mean(axis=1)

    @property
    def randomised(self) -> bool:
        """Whether any range has a width (the observation then carries information)."""
        r = self.array
        return bool(np.any(r[:, 1] > r[:, 0]))

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One context uniformly within the ranges, shape (3,) (``rng.uniform`` without its per-call cost)."""
        low, width = self._low_width
        return low + width * rng.random(3)

    @cached_property
    def _low_width(self) -> tuple[np.ndarray, np.ndarray]:
        """The ranges' lower ends and widths, (3,) each, read-only (every env reset draws from them)."""
        r = self.array
        low, width = r[:, 0], r[:, 1] - r[:, 0]
        low.flags.writeable = width.flags.writeable = False
        return low, width

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Observation bounds of a context (float32, (3,) each): what is physically admissible."""
        r = self.array
        low = np.array([-np.pi / 2, 0.0, 0.0], dtype=np.float32)
        high = np.array([np.pi / 2, max(10.0, r[1, 1]), max(10.0, r[2, 1])], dtype=np.float32)
        return low, high


@dataclass(frozen=True)
class TaskResult:
    """Every reward term and the limit-cycle data of a batch of B gaits, arrays of shape (B,).

    Attributes:
        reward: what an env pays: ``reward_forward + reward_ctrl``, or ``failure_reward``.
        reward_forward: ``velocity / velocity_unit`` (0 where invalid).
        reward_ctrl: ``-actuation_cost_weight * actuation_cost``.
        actuation_cost: the space's actuation cost (0 when its weight is 0: not computed).
        velocity: the velocity paid, m/s (guaranteed, or that of the cycle reached from the
            initial velocity).
        velocity_low, velocity_high: range of the average velocity over all cycles, m/s.
        alpha, beta: attractor bounds, m/s.
        unique: one cycle attracts every state.
        periods: Poincare-map evaluations.
        residual: ``|Phi(v) - v|`` at the reported cycles, m/s.
        valid: the gait has an attractor and its search finished.
    """

    reward: np.ndarray
    reward_forward: np.ndarray
    reward_ctrl: np.ndarray
    actuation_cost: np.ndarray
    velocity: np.ndarray
    velocity_low: np.ndarray
    velocity_high: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    unique: np.ndarray
    periods: np.ndarray
    residual: np.ndarray
    valid: np.ndarray

    def info(self) -> dict[str, np.ndarray]:
        """The fields as an info dict of arrays (a vector env's info)."""
        return {name: getattr(self, name) for name in _INFO_FIELDS}

    def item(self, g: int) -> dict:
        """Gait g's fields as Python scalars (a single env's info)."""
        return {name: getattr(self, name).item(g) for name in _INFO_FIELDS}


_INFO_FIELDS = tuple(f.name for f in fields(TaskResult) if f.name != "reward")


@dataclass(frozen=True)
class PeriodResult:
    """One actuation period of the closed loop from velocity ``v_start``.

    Attributes:
        v_end: barycentre velocity at the period's end, m/s.
        average_velocity: ``(xbar(T) - xbar(0)) / T``, m/s.
        reward, reward_forward, reward_ctrl, actuation_cost: as in ``TaskResult``.
        valid: the gait has an attractor (else the velocity stays and ``reward = failure_reward``).
    """

    v_end: float
    average_velocity: float
    reward: float
    reward_forward: float
    reward_ctrl: float
    actuation_cost: float
    valid: bool


_SETTINGS = ("reward_mode", "initial_velocity", "actuation_cost_weight", "failure_reward", "n_steps", "max_periods")


class GaitTask:
    """A gait space in a randomised terrain, with its reward: the door from envs and agents to physics.

    Args:
        space: the gait parameterisation (a ``GaitSpace``).
        ranges: the context ranges (``ContextRanges``).
        reward_mode: ``"guaranteed"`` (the lowest average velocity over all cycles: what a gait
            is sure to reach from any state) or ``"from_state"`` (the cycle reached from
            ``initial_velocity``).
        initial_velocity: m/s, for ``"from_state"``.
        actuation_cost_weight: weight of the actuation cost in the reward (>= 0).
        failure_reward: reward of a gait without attractor or whose search did not finish. None
            (the default): ``-(1 + max_shape_speed / velocity_unit + actuation_cost_weight *
            max_actuation_cost)``, below the reward of every valid gait in every context (a cycle's
            average velocity never exceeds the shape's speed, ``|v| <= max |w|``), so no optimiser is
            pushed towards gaits without attractor.
        n_steps: solver steps per period.
        max_periods: bound of each gait's search (Poincare-map evaluations).
    """

    def __init__(
        self,
        space: GaitSpace,
        ranges: ContextRanges | None = None,
        reward_mode: str = "guaranteed",
        initial_velocity: float = 0.0,
        actuation_cost_weight: float = 0.0,
        failure_reward: float | None = None,
        n_steps: int = DEFAULT_STEPS,
        max_periods: int = 400,
    ) -> None:
        if not isinstance(space, GaitSpace):
            raise TypeError(f"space must follow the GaitSpace protocol, got {type(space).__name__}")
        self.space = space
        self.ranges = ranges or ContextRanges()
        self.reward_mode = check.choice("reward_mode", reward_mode, REWARD_MODES)
        self.initial_velocity = check.finite("initial_velocity", initial_velocity)
        self.cost_weight = check.non_negative("actuation_cost_weight", actuation_cost_weight)
        if failure_reward is None:  # below every valid reward: forward >= -max|w| / unit, cost <= its bound
            failure_reward = -(1.0 + space.max_shape_speed / space.velocity_unit + self.cost_weight * space.max_actuation_cost)
        self.failure_reward = check.finite("failure_reward", failure_reward)
        self.n_steps = check.count("n_steps", n_steps, 4, 1 << 20)
        self.tol = Tolerances(max_periods=check.count("max_periods", max_periods, 1, 1 << 20))

    @classmethod
    def with_ranges(
        cls,
        space: GaitSpace,
        slope_range: tuple[float, float] = (0.0, 0.0),
        friction_scale_range: tuple[float, float] = (1.0, 1.0),
        mass_scale_range: tuple[float, float] = (1.0, 1.0),
        **settings,
    ) -> GaitTask:
        """The task of ``space`` with its context ranges given as an env's keywords take them
        (``slope_range``, ``friction_scale_range``, ``mass_scale_range``) and the other settings."""
        unknown = sorted(set(settings) - set(_SETTINGS))
        if unknown:
            known = ["slope_range", "friction_scale_range", "mass_scale_range", *_SETTINGS]
            own = [f.name for f in fields(space)] if is_dataclass(space) else []
            more = f" (and {unknown[1:]})" if len(unknown) > 1 else ""
            # Python's own wording first: wrappers (TorchRL's GymEnv) recognise it and retry without the keyword
            valid = f"valid keywords: the gait space's {own}, the task's {known}"
            raise TypeError(f"got an unexpected keyword argument {unknown[0]!r}{more}; {valid}")
        return cls(space, ContextRanges(slope_range, friction_scale_range, mass_scale_range), **settings)

    @property
    def dim(self) -> int:
        """Action dimension, the gait space's."""
        return self.space.dim

    def contexts(self, contexts: np.ndarray | None, n: int) -> np.ndarray:
        """Validated contexts for n gaits, shape (n, 3); None: the nominal context."""
        return check.contexts(self.ranges.nominal if contexts is None else contexts, n)

    def decode(self, actions: np.ndarray):
        """The decoded gaits (their schedules sampled at this task's ``n_steps``; ``.to_dict()`` gives
        JSON-ready lists): what the envs keep out of ``info`` so that it stays fixed-shape."""
        return self.space.decode(self.space.check_actions(actions), self.n_steps)

    def sample(self, actions: np.ndarray, contexts: np.ndarray | None = None) -> SampledCrawler:
        """The gaits of these actions in these contexts as one solver batch."""
        a = self.space.check_actions(actions)
        return self.space.sample(a, self.contexts(contexts, a.shape[0]), self.n_steps)

    def solve(
        self,
        actions: np.ndarray,
        contexts: np.ndarray | None = None,
        from_rest: bool = False,
        strict: bool = False,
        tol: Tolerances | None = None,
    ) -> LimitCycleBatch:
        """Limit cycles and verdicts of these gaits, ``CHUNK`` at a time (memory stays bounded and the
        arrays in cache for any batch size); borderline verdicts are re-checked on finer samplings.

        Args:
            actions: shape (B, dim) or (dim,).
            contexts: shape (B, 3) or (3,); None: the nominal context.
            from_rest, strict, tol: as for ``crawler_env.limit_cycles`` (default: this task's bound).
        """
        a = self.space.check_actions(actions)
        return self._solve(a, self.contexts(contexts, a.shape[0]), from_rest, strict, tol or self.tol)

    def _solve(self, a: np.ndarray, ctx: np.ndarray, from_rest: bool, strict: bool, tol: Tolerances) -> LimitCycleBatch:
        """``solve`` of validated actions (B, dim) and contexts (B, 3)."""
        fused = getattr(self.space, "solve_certified", None)  # an optional hook: gaits in compiled code throughout
        got = fused(a, ctx, self.n_steps, tol) if fused is not None else None
        if got is None:
            return self._solve_sampled(a, ctx, from_rest, strict, tol)
        lc, certified = got
        rest = np.flatnonzero(~certified)
        if rest.size:  # every outcome but a certified cycle, and every error, the ordinary way
            lc.put(rest, self._solve_sampled(a[rest], ctx[rest], from_rest, strict, tol))
        return lc

    def _solve_sampled(self, a: np.ndarray, ctx: np.ndarray, from_rest: bool, strict: bool, tol: Tolerances) -> LimitCycleBatch:
        """``_solve`` through sampled batches (``sample``, ``limit_cycles``)."""

        def chunk(rows: tuple[int, int]) -> LimitCycleBatch:
            acts, ctxs = a[rows[0] : rows[1]], ctx[rows[0] : rows[1]]

            def resample(g: int, n: int) -> SampledCrawler:
                return self.space.sample(acts[g : g + 1], ctxs[g : g + 1], n, validate=False)

            sampled = self.space.sample(acts, ctxs, self.n_steps, validate=False)
            return limit_cycles(sampled, self.n_steps, tol, False, from_rest, resample, strict)

        parts = run_tasks(chunk, task_rows(a.shape[0], CHUNK))
        return LimitCycleBatch.concatenate(parts) if parts else LimitCycleBatch.empty()

    def evaluate(self, actions: np.ndarray, contexts: np.ndarray | None = None, validate: bool = True) -> TaskResult:
        """Every reward term of these gaits (one batched solve).

        Args:
            actions: shape (B, dim) or (dim,).
            contexts: shape (B, 3) or (3,); None: the nominal context.
            validate: False for actions (B, dim) and contexts (B, 3) that ``check_actions`` and
                ``contexts`` returned (an env's own, checked once per step: for a single gait the
                checks cost a fifth of the evaluation).
        """
        a = self.space.check_actions(actions) if validate else actions
        ctx = self.contexts(contexts, a.shape[0]) if validate else contexts
        lc = self._solve(a, ctx, False, False, self.tol)
        valid = lc.converged & np.isfinite(lc.velocity_low)
        velocity = lc.velocity_low.copy()
        if self.reward_mode == "from_state":
            for g in np.flatnonzero(valid & ~lc.unique):
                one = self.space.sample(a[g], ctx[g], self.n_steps)
                rep = converge(one, [self.initial_velocity], lc[int(g)], self.n_steps, self.tol)
                velocity[g] = rep.average_velocity[0] if rep.converged[0] else np.nan
                valid[g] = bool(rep.converged[0])
        cost = self.space.actuation_cost(a, self.n_steps) if self.cost_weight else np.zeros(a.shape[0])
        # masks rather than np.where: numpy's SIMD select slows the compiled kernels of the next step (measured)
        invalid = ~valid
        forward = velocity / self.space.velocity_unit
        forward[invalid] = 0.0
        ctrl = -self.cost_weight * cost
        reward = forward + ctrl
        reward[invalid] = self.failure_reward
        return TaskResult(
            reward, forward, ctrl, cost, velocity, lc.velocity_low, lc.velocity_high, lc.alpha, lc.beta, lc.unique, lc.periods,
            lc.residual, valid,
        )  # fmt: skip

    def period(self, action: np.ndarray, context: np.ndarray | None, v_start: float) -> PeriodResult:
        """One actuation period of gait ``action`` from barycentre velocity ``v_start`` (m/s)."""
        a = self.space.check_actions(action)
        if a.shape[0] != 1:
            raise ValueError("period takes one action")
        v0 = check.finite("v_start", v_start)
        sampled = self.space.sample(a, self.contexts(context, 1), self.n_steps)
        cost = float(self.space.actuation_cost(a, self.n_steps)[0]) if self.cost_weight else 0.0
        lo, hi = sampled.dissipation_bounds(strict=False)
        if not (np.isfinite(lo[0]) and np.isfinite(hi[0])):
            return PeriodResult(v0, float("nan"), self.failure_reward, 0.0, -self.cost_weight * cost, cost, False)
        res = poincare_pairs(sampled, np.zeros(1, dtype=np.int64), np.array([v0]))
        average = float(res.displacement[0]) / float(sampled.period[0])
        forward = average / self.space.velocity_unit
        ctrl = -self.cost_weight * cost
        return PeriodResult(float(res.v_end[0]), average, forward + ctrl, forward, ctrl, cost, True)
