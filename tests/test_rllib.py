"""RLlib (its own environment: its extra pins gymnasium 1.2.2): PPO with two remote env runners
trains on the crawler_env:<id> form. Skipped where RLlib is not installed (see examples/rllib_ppo.py)."""

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray.rllib", exc_type=ImportError)
ROOT = Path(__file__).resolve().parents[1]


def test_rllib_ppo_with_remote_env_runners():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import rllib_ppo
    finally:
        sys.path.pop(0)
    returns = rllib_ppo.main(iterations=2, runners=2)
    assert len(returns) == 2 and np.all(np.isfinite(returns))
