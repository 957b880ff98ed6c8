"""Agents that learn crawler gaits: stable-baselines3 algorithms, direct-optimisation baselines,
evaluation and the convergence check. The only layer (with ``train.py``) that imports torch."""

from .baselines import CMAESBaseline, RandomSearchBaseline
from .convergence import ConvergenceCheck, convergence_check
from .evaluation import GaitReport, evaluate_gait
from .gait_library import GaitLibrary, LibraryPolicy, build_library
from .hyperparams import ALGORITHMS, HYPERPARAMS, hyperparams_for
from .vec_env import NativeVecEnv, make_sb3_env

__all__ = [
    "CMAESBaseline",
    "RandomSearchBaseline",
    "ConvergenceCheck",
    "convergence_check",
    "GaitReport",
    "evaluate_gait",
    "GaitLibrary",
    "LibraryPolicy",
    "build_library",
    "ALGORITHMS",
    "HYPERPARAMS",
    "hyperparams_for",
    "NativeVecEnv",
    "make_sb3_env",
]
