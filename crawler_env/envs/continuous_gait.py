"""``crawler_env/ContinuousGait-v0``: peristalsis of a continuous body."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..models import DEFAULT_STEPS, GRAVITY, ContinuousCrawler
from ..sampled import stack_sampled
from .evaluation import context_box_bounds, context_ranges, draw_context, evaluate_sampled


class ContinuousGaitEnv(gym.Env):
    """
    ## Description
    A continuous body ``[0, L]`` (paper, section 4) driven by a travelling wave of stretch
    with a travelling wave of grip (peristalsis). Dry friction over the body is integrated
    exactly per cell, so ``th:Cdry`` holds: with positive friction every gait is unique.
    One step per episode; the reward is the asymptotic average velocity.

    ## Action Space
    ``Box(-1, 1, (4,), float32)``, each entry mapped affinely from [-1, 1]:

    | index | quantity | range |
    |---|---|---|
    | 0 | stretch amplitude A: ``phi = 1 + A sin(2 pi (t/T - k xi/L))`` | [0, max_amplitude] |
    | 1 | waves on the body k (sign: direction of travel) | [-max_waves, max_waves] |
    | 2 | grip depth | [0, 1] |
    | 3 | grip phase relative to the stretch wave | [-pi, pi] rad |

    Grip ``= grip_min + (1 - grip_min) (1 + depth sin(wave + phase)) / 2`` scales friction.

    ## Observation Space
    ``Box(low, high, (3,), float32)``: slope (rad), friction scale, mass scale.

    ## Rewards
    ``v / (max_amplitude L / period)`` with ``v`` the guaranteed average velocity (m/s),
    or ``failure_reward`` for a gait without cycle.

    ## Starting State
    The context is drawn from its ranges with ``np_random``.

    ## Episode End
    One step: ``terminated = True``.

    ## Arguments
    | parameter | type | default | description |
    |---|---|---|---|
    | `length` | float | 0.1 | body length L, m |
    | `density` | float | 1.0 | kg/m |
    | `mu_forward`, `mu_backward` | float | 0.2, 0.5 | dry friction (times rho g) per unit length |
    | `period` | float | 0.5 | s |
    | `max_amplitude` | float | 0.3 | largest stretch amplitude (< 1) |
    | `max_waves` | float | 2.0 | largest number of waves on the body |
    | `grip_min` | float | 0.1 | lowest grip |
    | `cells` | int | 24 | body cells |
    | `slope_range`, `friction_scale_range`, `mass_scale_range` | (float, float) | fixed | context randomisation |
    | `failure_reward` | float | -1.0 | reward of a gait without a cycle |
    | `render_mode` | str | None | "rgb_array" |

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        length: float = 0.1,
        density: float = 1.0,
        mu_forward: float = 0.2,
        mu_backward: float = 0.5,
        period: float = 0.5,
        max_amplitude: float = 0.3,
        max_waves: float = 2.0,
        grip_min: float = 0.1,
        cells: int = 24,
        slope_range: tuple[float, float] = (0.0, 0.0),
        friction_scale_range: tuple[float, float] = (1.0, 1.0),
        mass_scale_range: tuple[float, float] = (1.0, 1.0),
        failure_reward: float = -1.0,
        n_steps: int = DEFAULT_STEPS,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        if not 0 < max_amplitude < 1:
            raise ValueError("max_amplitude must lie in (0, 1) so that the stretch stays positive")
        if not 0 <= grip_min <= 1:
            raise ValueError("grip_min must lie in [0, 1]")
        for name, v in (("length", length), ("density", density), ("period", period), ("max_waves", max_waves)):
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        self.p = dict(
            length=length,
            density=density,
            mu_f=mu_forward,
            mu_b=mu_backward,
            period=period,
            A=max_amplitude,
            k=max_waves,
            grip_min=grip_min,
            cells=int(cells),
        )
        self.ranges = context_ranges(slope_range, friction_scale_range, mass_scale_range)
        self.failure_reward, self.n_steps = float(failure_reward), int(n_steps)
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(*context_box_bounds(self.ranges), (3,), np.float32)
        self.render_mode = render_mode
        self._context = self.ranges.mean(axis=1)
        self._last: tuple[np.ndarray, float] | None = None

    @property
    def velocity_unit(self) -> float:
        return self.p["A"] * self.p["length"] / self.p["period"]

    def crawler(self, action: np.ndarray, context: np.ndarray) -> ContinuousCrawler:
        """The body of one (clipped) action in one context."""
        a = np.clip(np.asarray(action, dtype=float), -1, 1)
        p = self.p
        amp, waves = p["A"] * (a[0] + 1) / 2, p["k"] * a[1]
        depth, phase = (a[2] + 1) / 2, np.pi * a[3]
        slope, fscale, mscale = context
        L, T, gmin = p["length"], p["period"], p["grip_min"]
        rho = p["density"] * mscale
        weight = rho * GRAVITY * fscale

        def wave(t, xi):
            return 2 * np.pi * (t / T - waves * xi / L)

        def grip(t, xi):
            return gmin + (1 - gmin) * 0.5 * (1 + depth * np.sin(wave(t, xi) + phase))

        return ContinuousCrawler(
            body=(0.0, L),
            density=rho,
            stretch=lambda t, xi: 1 + amp * np.sin(wave(t, xi)),
            period=T,
            mu_plus=lambda t, xi: p["mu_f"] * weight * grip(t, xi),
            mu_minus=lambda t, xi: p["mu_b"] * weight * grip(t, xi),
            slope=slope,
            cells=p["cells"],
        )

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._context = draw_context(self.np_random, self.ranges)
        self._last = None
        return self._context.astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = np.asarray(action, dtype=float)
        if a.shape != (4,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be a finite vector of shape (4,), got {a!r}")
        try:
            sampled = stack_sampled([self.crawler(a, self._context).sample(self.n_steps)])
        except ValueError as err:  # no attractor in this context
            return self._context.astype(np.float32), self.failure_reward, True, False, {"valid": False, "error": str(err)}
        ev = evaluate_sampled(sampled, "guaranteed", 0.0, self.n_steps)
        info = {
            k: getattr(ev, k)[0].item()
            for k in ("velocity", "velocity_low", "velocity_high", "alpha", "beta", "unique", "periods", "residual", "valid")
        }
        reward = info["velocity"] / self.velocity_unit if info["valid"] else self.failure_reward
        self._last = (np.clip(a, -1, 1), info["velocity"])
        return self._context.astype(np.float32), float(reward), True, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode")
            return None
        from .render import cycle_frame

        action, velocity = self._last if self._last else (np.zeros(4), float("nan"))
        sampled = self.crawler(action, self._context).sample(self.n_steps)
        v0 = velocity if np.isfinite(velocity) else 0.0
        return cycle_frame(sampled, v0, None, velocity, "ContinuousGait-v0 (body nodes)")
