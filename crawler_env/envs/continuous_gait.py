"""``crawler_env/ContinuousGait-v0``: peristalsis of a continuous body."""

from __future__ import annotations

from typing import Any

from ..body_gaits import BodyGaitSpace
from ..tasks import GaitTask
from .gait_env import GaitEnv, GaitVectorEnv


def body_gait_task(
    length: float = 0.1,
    density: float = 1.0,
    mu_forward: float = 0.2,
    mu_backward: float = 0.5,
    period: float = 0.5,
    max_amplitude: float = 0.3,
    max_waves: float = 2.0,
    grip_min: float = 0.1,
    cells: int = 24,
    **task: Any,
) -> GaitTask:
    """The task of ``ContinuousGait-v0`` from the env's keywords: the body gait space's, then the
    task's (``GaitTask.with_ranges``: context ranges, reward settings, ``n_steps``)."""
    space = BodyGaitSpace(length, density, mu_forward, mu_backward, period, max_amplitude, max_waves, grip_min, cells)
    return GaitTask.with_ranges(space, **task)


class ContinuousGaitEnv(GaitEnv):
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
    ``v / (max_amplitude L / period) - actuation_cost_weight * mean((phi' T / max_amplitude)^2)``
    with ``v`` the guaranteed average velocity (m/s), or ``failure_reward`` for a gait without cycle.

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
    | `reward_mode`, `initial_velocity` | str, float | "guaranteed", 0.0 | as for `DiscreteGait-v0` |
    | `actuation_cost_weight` | float | 0.0 | weight of the actuation cost |
    | `failure_reward` | float | None | reward of a gait without a cycle; None: below every valid gait's (see `GaitTask`) |
    | `n_steps` | int | 256 | solver steps per period |
    | `render_mode` | str | None | "rgb_array" |

    ## Info
    As ``DiscreteGait-v0``'s: ``velocity``, ``velocity_low``/``velocity_high``,
    ``alpha``/``beta``, ``unique``, ``periods``, ``residual``, ``valid``, the reward terms.

    ## The task
    ``env.unwrapped.task`` is the env's ``crawler_env.tasks.GaitTask`` over a
    ``crawler_env.body_gaits.BodyGaitSpace``; ``gym.make_vec`` gives the native vector env
    (one batched solve per step).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    title = "ContinuousGait-v0 (body nodes)"

    def __init__(self, render_mode: str | None = None, **kwargs) -> None:
        super().__init__(body_gait_task(**kwargs), render_mode)


class ContinuousGaitVectorEnv(GaitVectorEnv):
    """Native vector version of ``ContinuousGaitEnv`` (see ``GaitVectorEnv``)."""

    make_task = staticmethod(body_gait_task)
    env_class = ContinuousGaitEnv
