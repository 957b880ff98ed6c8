"""``crawler_env/DiscreteGait-v0``: one step per episode, the action is the gait."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..gaits import DiscreteGaitSpace
from ..models import DEFAULT_STEPS
from .evaluation import context_box_bounds, context_ranges, draw_context, evaluate_actions

INFO_KEYS = ("velocity", "velocity_low", "velocity_high", "alpha", "beta", "unique", "periods", "residual", "valid")


class _GaitTask:
    """Everything the single and the vector env share: spaces, context draw, reward."""

    def __init__(
        self,
        n_masses: int = 3,
        mass: float = 0.1,
        mu_forward: float = 0.2,
        mu_backward: float = 0.5,
        period: float = 0.5,
        rest_length: float = 0.03,
        stroke: float = 0.01,
        harmonics: int = 2,
        grip_harmonics: int = 1,
        grip_min: float = 0.1,
        waveform: str = "smooth",
        knots: int = 4,
        slope_range: tuple[float, float] = (0.0, 0.0),
        friction_scale_range: tuple[float, float] = (1.0, 1.0),
        mass_scale_range: tuple[float, float] = (1.0, 1.0),
        reward_mode: str = "guaranteed",
        initial_velocity: float = 0.0,
        actuation_cost_weight: float = 0.0,
        failure_reward: float = -1.0,
        n_steps: int = DEFAULT_STEPS,
    ) -> None:
        self.space = DiscreteGaitSpace(
            n_masses,
            mass,
            mu_forward,
            mu_backward,
            period,
            rest_length,
            stroke,
            harmonics,
            grip_harmonics,
            grip_min,
            waveform,
            knots,
        )
        self.ranges = context_ranges(slope_range, friction_scale_range, mass_scale_range)
        if reward_mode not in ("guaranteed", "from_state"):
            raise ValueError(f"reward_mode must be 'guaranteed' or 'from_state', got {reward_mode!r}")
        for name, value in (
            ("initial_velocity", initial_velocity),
            ("actuation_cost_weight", actuation_cost_weight),
            ("failure_reward", failure_reward),
        ):
            if not np.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if actuation_cost_weight < 0:
            raise ValueError("actuation_cost_weight must be non-negative")
        self.reward_mode, self.initial_velocity = reward_mode, float(initial_velocity)
        self.cost_weight, self.failure_reward, self.n_steps = float(actuation_cost_weight), float(failure_reward), int(n_steps)
        self.action_space = spaces.Box(-1.0, 1.0, (self.space.dim,), np.float32)
        self.observation_space = spaces.Box(*context_box_bounds(self.ranges), (3,), np.float32)

    def evaluate(self, actions: np.ndarray, contexts: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        a = self.space.check_actions(actions)
        ev = evaluate_actions(self.space, a, contexts, self.reward_mode, self.initial_velocity, self.n_steps)
        cost = self.space.actuation_cost(a, self.n_steps) if self.cost_weight else np.zeros(a.shape[0])
        forward = ev.velocity / self.space.velocity_unit
        reward = np.where(ev.valid, forward - self.cost_weight * cost, self.failure_reward)
        info = {k: getattr(ev, k) for k in INFO_KEYS}
        info.update(reward_forward=np.where(ev.valid, forward, 0.0), reward_ctrl=-self.cost_weight * cost, actuation_cost=cost)
        return reward, info


class DiscreteGaitEnv(gym.Env):
    """
    ## Description
    A 3-mass crawler (Gidoni, Margheri & Rebelo 2022, section 3) on a line with
    anisotropic dry friction. The agent chooses a whole **gait**: a periodic schedule of
    the two link lengths and of the grip of each mass (a factor in ``[grip_min, 1]`` on its
    friction; ``grip_min = 0`` lifts a foot). The reward is the **asymptotic average
    velocity** of the limit cycle the gait converges to, computed exactly (sticking
    included) by ``crawler_env.limit_cycles``.

    ## Action Space
    ``Box(-1, 1, (d,), float32)``, decoded by ``crawler_env.gaits.DiscreteGaitSpace``
    (``d = 17`` by default: per link 2 cosine + 2 sine harmonics of the stroke, per mass a
    mean and 1 harmonic of the grip). Every action decodes to a valid gait; actions
    outside the box are clipped to it; NaN or infinite actions raise ``ValueError``.

    ## Observation Space
    ``Box([-pi/2, 0, 0], [pi/2, 10, 10], (3,), float32)``: the context drawn at reset.

    | index | quantity | unit |
    |---|---|---|
    | 0 | ground slope (positive: uphill) | rad |
    | 1 | friction scale | - |
    | 2 | mass scale | - |

    ## Rewards
    ``reward = v / (stroke / period) - actuation_cost_weight * mean(sum_j (l_j' T / stroke)^2)``
    where ``v`` (m/s) is the **guaranteed** velocity, the lowest average velocity over all
    limit cycles (``reward_mode="guaranteed"``), or that of the cycle reached from
    ``initial_velocity`` (``reward_mode="from_state"``). A gait with no attractor (the
    friction cannot hold the load) or whose search exceeds its bound gets
    ``failure_reward`` and ``info["valid"] = False``.

    ## Starting State
    The context is drawn uniformly from the three ranges with ``np_random``.

    ## Episode End
    Every episode is one step: ``terminated = True`` after the first step.

    ## Arguments
    | parameter | type | default | description |
    |---|---|---|---|
    | `n_masses` | int | 3 | masses in the chain |
    | `mass` | float | 0.1 | each mass, kg |
    | `mu_forward`, `mu_backward` | float | 0.2, 0.5 | dry friction coefficients (times m g) |
    | `period` | float | 0.5 | actuation period T, s |
    | `rest_length`, `stroke` | float | 0.03, 0.01 | link rest length and largest deviation, m |
    | `harmonics`, `grip_harmonics` | int | 2, 1 | Fourier harmonics of links and grips |
    | `grip_min` | float | 0.1 | lowest grip |
    | `waveform` | str | "smooth" | or "piecewise_linear" (triangle waves, `knots` per period) |
    | `slope_range`, `friction_scale_range`, `mass_scale_range` | (float, float) | fixed | context randomisation |
    | `reward_mode` | str | "guaranteed" | or "from_state" |
    | `initial_velocity` | float | 0.0 | m/s, for "from_state" |
    | `actuation_cost_weight` | float | 0.0 | weight of the actuation cost |
    | `failure_reward` | float | -1.0 | reward of a gait without a cycle |
    | `n_steps` | int | 256 | solver steps per period |
    | `render_mode` | str | None | "rgb_array" or "human" |

    ## Info
    ``velocity`` (paid, m/s), ``velocity_low``/``velocity_high`` (range over all cycles),
    ``alpha``/``beta`` (attractor, m/s), ``unique``, ``periods``, ``residual``, ``valid``,
    ``reward_forward``, ``reward_ctrl``, ``actuation_cost``, ``gait`` (decoded schedules).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.task = _GaitTask(**kwargs)
        self.action_space = self.task.action_space
        self.observation_space = self.task.observation_space
        self.render_mode = render_mode
        self._context = self.task.ranges.mean(axis=1)
        self._last: tuple[np.ndarray, float] | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._context = draw_context(self.np_random, self.task.ranges)
        self._last = None
        return self._context.astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        reward, info = self.task.evaluate(np.asarray(action)[None], self._context[None])
        out = {k: (v[0].item() if isinstance(v[0], np.generic) else v[0]) for k, v in info.items()}
        out["gait"] = self.task.space.decode(action, self.task.n_steps).to_dict()
        self._last = (self.task.space.check_actions(action)[0], out["velocity"])
        if self.render_mode == "human":
            self.render()
        return self._context.astype(np.float32), float(reward[0]), True, False, out

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from .render import cycle_frame, show

        action = self._last[0] if self._last else np.zeros(self.task.space.dim)
        sampled = self.task.space.sample(action, self._context, self.task.n_steps)
        velocity = self._last[1] if self._last else float("nan")
        v0 = 0.0 if not np.isfinite(velocity) else velocity
        grips = self.task.space.decode(action, self.task.n_steps).grips[0]
        frame = cycle_frame(sampled, v0, grips, velocity, f"DiscreteGait-v0, context {np.round(self._context, 3).tolist()}")
        if self.render_mode == "human":
            show(frame)
            return None
        return frame


class DiscreteGaitVectorEnv(VectorEnv):
    """Native vector version of ``DiscreteGaitEnv``: the whole batch in one batched solve.

    Same numbers as ``num_envs`` single envs seeded ``seed, seed + 1, ...``. Autoreset
    mode is ``SAME_STEP`` (every episode is one step): the returned observation is the
    next episode's context and ``info["final_obs"]`` holds the finished one's.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None, **kwargs: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError("max_episode_steps must be >= 1")
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps  # every episode lasts one step, within any limit
        self.task = _GaitTask(**kwargs)
        self.render_mode = render_mode
        self.single_action_space = self.task.action_space
        self.single_observation_space = self.task.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self._contexts = np.tile(self.task.ranges.mean(axis=1), (self.num_envs, 1))

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        if seed is not None:
            seeds = seed if isinstance(seed, (list, tuple)) else [seed + i for i in range(self.num_envs)]
            self._rngs = [gym.utils.seeding.np_random(s)[0] for s in seeds]
            self.np_random = self._rngs[0]
        self._contexts = np.stack([draw_context(r, self.task.ranges) for r in self._rngs])
        return self._contexts.astype(np.float32), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, self.task.space.dim):
            raise ValueError(f"actions must have shape {(self.num_envs, self.task.space.dim)}, got {actions.shape}")
        reward, info = self.task.evaluate(actions, self._contexts)
        final = self._contexts.astype(np.float32)
        self._contexts = np.stack([draw_context(r, self.task.ranges) for r in self._rngs])
        info = dict(info)
        info["final_obs"] = np.array(list(final), dtype=object)
        info["_final_obs"] = np.ones(self.num_envs, dtype=bool)
        done = np.ones(self.num_envs, dtype=bool)
        return self._contexts.astype(np.float32), reward.astype(np.float64), done, np.zeros(self.num_envs, dtype=bool), info
