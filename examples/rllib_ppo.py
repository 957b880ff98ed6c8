"""RLlib PPO on a crawler_env id with remote env runners: the tested configuration.

RLlib's extra pins its own gymnasium (1.2.2 for ray 2.61), so install it in its own environment:

    python3 -m venv .venv-rllib && . .venv-rllib/bin/activate
    python3 -m pip install torch==2.13.0 "ray[rllib]" -e ".[agents]"
    python3 examples/rllib_ppo.py --iterations 5

The env is given as ``crawler_env:crawler_env/DiscreteGait-v0``: the remote env runners are fresh
processes that never imported crawler_env, and Gymnasium 1.x imports no plugins, so the bare id
raises ``NamespaceNotFound`` there; the ``module:id`` form imports the package first.
"""

from __future__ import annotations

import argparse
from typing import Any


def make_config(
    env_id: str = "crawler_env:crawler_env/DiscreteGait-v0", env_config: dict[str, Any] | None = None, runners: int = 2
):
    """A ``PPOConfig`` for a one-step gait env: no discounting (every episode is one step), short rollouts.

    Args:
        env_id: the env, in the ``crawler_env:<id>`` form (see the module docstring).
        env_config: the env's keywords (``slope_range``, ``n_steps``, ...).
        runners: remote env runners (0: sample in the driver).
    """
    from ray.rllib.algorithms.ppo import PPOConfig

    return (
        PPOConfig()
        .environment(env_id, env_config=env_config or {})
        .env_runners(num_env_runners=runners, num_envs_per_env_runner=8, rollout_fragment_length=16)
        .training(
            gamma=0.0,
            lambda_=1.0,
            lr=1e-3,
            train_batch_size_per_learner=256,
            minibatch_size=64,
            num_epochs=5,
            entropy_coeff=0.0,
        )
        .rl_module(model_config={"fcnet_hiddens": [64, 64]})
        .debugging(seed=0)
    )


def main(iterations: int = 5, runners: int = 2) -> list[float]:
    """Train ``iterations`` PPO iterations; returns the mean episode return after each (reward units)."""
    import ray

    ray.init(include_dashboard=False, configure_logging=False, log_to_driver=False)
    try:
        algo = make_config(runners=runners).build_algo()
        returns = []
        for i in range(iterations):
            result = algo.train()
            ret = result["env_runners"]["episode_return_mean"]
            returns.append(float(ret))
            print(f"iteration {i + 1}: mean episode return {ret:.3f} (velocity in units of stroke/period)")
        algo.stop()
        return returns
    finally:
        ray.shutdown()


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--runners", type=int, default=2, help="remote env runners")
    args = ap.parse_args()
    main(args.iterations, args.runners)
