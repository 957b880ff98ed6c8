"""``crawler_env/DiscreteGait-v0``: one step per episode, the action is the gait."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..gaits import DiscreteGaitSpace
from ..tasks import GaitTask
from .gait_env import GaitEnv, GaitVectorEnv


def discrete_gait_task(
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
    **task: Any,
) -> GaitTask:
    """The task of ``DiscreteGait-v0`` (and ``DiscreteControl-v0``) from the env's keywords: the gait
    space's, then the task's (``GaitTask.with_ranges``: context ranges, reward settings, ``n_steps``)."""
    space = DiscreteGaitSpace(
        n_masses, mass, mu_forward, mu_backward, period, rest_length, stroke, harmonics, grip_harmonics, grip_min, waveform, knots
    )
    return GaitTask.with_ranges(space, **task)


class DiscreteGaitEnv(GaitEnv):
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
    | `failure_reward` | float | None | reward of a gait without a cycle; None: below every valid gait's (see `GaitTask`) |
    | `n_steps` | int | 256 | solver steps per period |
    | `render_mode` | str | None | "rgb_array" or "human" |

    ## Info
    ``velocity`` (paid, m/s), ``velocity_low``/``velocity_high`` (range over all cycles),
    ``alpha``/``beta`` (attractor, m/s), ``unique``, ``periods``, ``residual``, ``valid``,
    ``reward_forward``, ``reward_ctrl``, ``actuation_cost``: fixed-shape scalars only (what TorchRL and
    the vector envs batch). The decoded gait (schedules sampled over a period) is
    ``env.unwrapped.task.decode(action)``.

    ## The task
    ``env.unwrapped.task`` is the env's ``crawler_env.tasks.GaitTask`` (its gait space, context
    ranges and reward; ``task.evaluate(actions, contexts)`` scores a batch in one solve) and
    ``env.unwrapped.context`` the current context: the public way to the physics.

    ## Version History
    * v0: initial version.
    """

    title = "DiscreteGait-v0"

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(discrete_gait_task(**kwargs), render_mode)

    def _grips(self, action: np.ndarray) -> np.ndarray:
        return self.task.space.decode(action, self.task.n_steps).grips[0]


class DiscreteGaitVectorEnv(GaitVectorEnv):
    """Native vector version of ``DiscreteGaitEnv`` (see ``GaitVectorEnv``)."""

    make_task = staticmethod(discrete_gait_task)
    env_class = DiscreteGaitEnv
