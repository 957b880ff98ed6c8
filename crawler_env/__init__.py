"""crawler_env: limit cycles of dynamic crawlers with prescribed shape, and Gymnasium envs.

The dynamics library (schedules, friction laws, models, solver, limit cycles) follows
Gidoni, Margheri & Rebelo (2022), "Limit cycles for dynamic crawling locomotors with
periodic prescribed shape". ``import crawler_env`` does not import torch.
"""

from . import _numba_cache  # noqa: F401  first: a read-only install gets a cache folder before any kernel is defined
from .friction import (
    FrictionLaw,
    StribeckTable,
    anisotropic_dry,
    anisotropic_viscous,
    bingham,
    dry,
    frictionless,
    stribeck,
    viscous,
)
from .limit_cycle import (
    ConvergenceReport,
    Cycle,
    CycleProfile,
    LimitCycle,
    LimitCycleBatch,
    Tolerances,
    converge,
    limit_cycle,
    limit_cycles,
)
from .models import DEFAULT_STEPS, GRAVITY, ContinuousCrawler, DiscreteCrawler
from .sampled import SampledCrawler
from .schedules import Affine, Constant, Fourier, FunctionSchedule, PiecewiseLinear, Schedule, Sum, trapezoid_wave, triangle_wave
from .solver import PoincareResult, SolverError, Trajectory, poincare, simulate
from .tiers import interpret_seconds, set_interpret_seconds

__version__ = "0.1.0"

__all__ = [
    "FrictionLaw",
    "StribeckTable",
    "anisotropic_dry",
    "anisotropic_viscous",
    "bingham",
    "dry",
    "frictionless",
    "stribeck",
    "viscous",
    "ConvergenceReport",
    "Cycle",
    "CycleProfile",
    "LimitCycle",
    "LimitCycleBatch",
    "Tolerances",
    "converge",
    "limit_cycle",
    "limit_cycles",
    "DEFAULT_STEPS",
    "GRAVITY",
    "ContinuousCrawler",
    "DiscreteCrawler",
    "SampledCrawler",
    "Affine",
    "Constant",
    "Fourier",
    "FunctionSchedule",
    "PiecewiseLinear",
    "Schedule",
    "Sum",
    "trapezoid_wave",
    "triangle_wave",
    "PoincareResult",
    "SolverError",
    "Trajectory",
    "poincare",
    "simulate",
    "interpret_seconds",
    "set_interpret_seconds",
    "__version__",
]

from . import envs  # noqa: E402, F401  registers the Gymnasium ids "crawler_env/..."
