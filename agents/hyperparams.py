"""Default hyperparameters per env id and algorithm, kept as data (RL Baselines3 Zoo style)."""

from __future__ import annotations

from typing import Any

ALGORITHMS = ("ppo", "sac", "td3", "cma", "random")
SB3_ALGORITHMS = ("ppo", "sac", "td3")
RUN_DEFAULTS = {"n_timesteps": 16_384, "n_envs": 16}
"""The default budget and vector width of train.py (its TrainOptions), also written into the zoo's files."""

ENV_TIMESTEPS = {"crawler_env/DiscreteControl-v0": 65_536}
"""Envs whose default budget differs: the closed loop's policy needs 4x the default's periods to
reach 0.95 of the best fixed gait (benchmarks/RESULTS.md)."""


def default_timesteps(env_id: str) -> int:
    """train.py's default budget (gait evaluations = env steps) on ``env_id``."""
    return ENV_TIMESTEPS.get(env_id, RUN_DEFAULTS["n_timesteps"])


# SAC and TD3 share one off-policy setting (hyperparams_for hands out deep copies)
_OFF_POLICY: dict[str, Any] = dict(
    learning_rate=1e-3,
    buffer_size=50_000,
    learning_starts=256,
    batch_size=128,
    gamma=0.0,
    train_freq=1,
    gradient_steps=-1,  # one update per transition collected (16 per vector step)
    policy_kwargs=dict(net_arch=[64, 64]),
)

_DISCRETE_GAIT: dict[str, dict[str, Any]] = {
    # one-step episodes: a contextual bandit, so no discounting and short rollouts
    "ppo": dict(
        n_steps=32,
        batch_size=128,
        n_epochs=10,
        gamma=0.0,
        gae_lambda=1.0,
        # decaying linearly to 0 (the zoo's "lin_"): over seeds 0-4 of the default run 0.936-0.973 of CMA-ES
        # (mean 0.948), against 0.928-0.962 (0.946) at a constant 1e-3 (benchmarks/RESULTS.md, 2026-12-22)
        learning_rate="lin_3e-3",
        ent_coef=0.0,
        clip_range=0.2,
        policy_kwargs=dict(net_arch=[64, 64], log_std_init=-0.5),
    ),
    "sac": _OFF_POLICY,
    # exploration noise in the zoo's words (train.py builds SB3's NormalActionNoise from them)
    "td3": dict(_OFF_POLICY, noise_type="normal", noise_std=0.2),
    "cma": dict(sigma0=0.5, popsize=16),
    "random": dict(batch=64),
}

HYPERPARAMS: dict[str, dict[str, dict[str, Any]]] = {
    "crawler_env/DiscreteGait-v0": _DISCRETE_GAIT,
    # 4 wave parameters, a smooth landscape: PPO's mean moves too slowly at 1e-3 (0.82 of CMA-ES at 16384
    # evaluations); at 3e-3 it reaches 0.997-1.007 over seeds 0-2, above random search (benchmarks/RESULTS.md)
    "crawler_env/ContinuousGait-v0": {**_DISCRETE_GAIT, "ppo": dict(_DISCRETE_GAIT["ppo"], learning_rate=3e-3)},
    "crawler_env/DiscreteControl-v0": {
        **_DISCRETE_GAIT,
        # greedy per period (gamma 0) with the gait envs' settings: a period's start velocity barely changes the
        # best gait for it (gamma 0.9, lr 3e-4 gave 0.108 of the best fixed gait). The lr decays linearly to 0 (the
        # zoo's "lin_") so the mean gait settles instead of jittering at the end: 0.942-0.975 of the best fixed
        # gait over seeds 0-4, against 0.926-0.949 at a constant 1e-3 (benchmarks/RESULTS.md); the gait env's now too
        "ppo": dict(_DISCRETE_GAIT["ppo"], learning_rate="lin_3e-3"),
        "sac": dict(_DISCRETE_GAIT["sac"], gamma=0.9),
        "td3": dict(_DISCRETE_GAIT["td3"], gamma=0.9),
    },
}


def hyperparams_for(env_id: str, algo: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """A copy of the defaults of ``algo`` on ``env_id``, with ``overrides`` (train.py's ``--hyperparams``,
    whose names ``TrainOptions.validate`` checks) replacing keys; a ``policy_kwargs`` override updates the
    default's entries instead of replacing them all.

    Raises:
        ValueError: listing the valid choices for an unknown env id or algorithm.
    """
    if env_id not in HYPERPARAMS:
        raise ValueError(f"unknown env {env_id!r}; choose one of {sorted(HYPERPARAMS)}")
    if algo not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algo!r}; choose one of {list(ALGORITHMS)}")
    import copy

    out = copy.deepcopy(HYPERPARAMS[env_id][algo])
    overrides = copy.deepcopy(overrides or {})
    if isinstance(overrides.get("policy_kwargs"), dict):
        overrides["policy_kwargs"] = {**out.get("policy_kwargs", {}), **overrides["policy_kwargs"]}
    out.update(overrides)
    return out


SCHEDULED = ("learning_rate", "clip_range")
"""Hyperparameters that may be given as the zoo's ``"lin_<value>"``: linear from value to 0 over training."""


ACTIVATIONS = ("Tanh", "ReLU", "LeakyReLU", "ELU", "GELU", "SiLU")
"""Names ``policy_kwargs.activation_fn`` may be given as (``"ReLU"`` or the zoo's ``"nn.ReLU"``): torch.nn's classes."""


def activation(name: str) -> type:
    """The ``torch.nn`` activation class of this name (``"ReLU"``, ``"nn.ReLU"``; one of ``ACTIVATIONS``).

    Raises:
        ValueError: for another name.
    """
    bare = name.removeprefix("nn.")
    if bare not in ACTIVATIONS:
        raise ValueError(f"activation_fn {name!r}: choose one of {list(ACTIVATIONS)} (or 'nn.<name>')")
    import torch.nn

    return getattr(torch.nn, bare)


def sb3_kwargs(hyperparams: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Keyword arguments for the SB3 constructor: the zoo-style ``noise_type``/``noise_std`` become an action
    noise, ``"lin_<value>"`` (``learning_rate``, ``clip_range``) SB3's ``LinearSchedule(value, 0, 1)``, and a
    ``policy_kwargs.activation_fn`` named by a string (``"nn.ReLU"``) torch's class, as rl-zoo3 reads the same
    files.

    Raises:
        ValueError: for a string that is not ``"lin_<number>"``, an unknown activation name.
    """
    kwargs = dict(hyperparams)
    for key in SCHEDULED:
        value = kwargs.get(key)
        if isinstance(value, str):
            from stable_baselines3.common.utils import LinearSchedule

            kind, _, start = value.partition("_")
            try:
                initial = float(start) if kind == "lin" else None
            except ValueError:
                initial = None
            if initial is None:
                raise ValueError(f"{key} {value!r}: give a number or 'lin_<number>' (linear to 0)")
            kwargs[key] = LinearSchedule(initial, 0.0, 1.0)
    pk = kwargs.get("policy_kwargs")
    if isinstance(pk, dict) and isinstance(pk.get("activation_fn"), str):
        kwargs["policy_kwargs"] = {**pk, "activation_fn": activation(pk["activation_fn"])}
    noise, std = kwargs.pop("noise_type", None), kwargs.pop("noise_std", None)
    if noise is not None:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}[noise]
        kwargs["action_noise"] = cls(np.zeros(n_actions), std * np.ones(n_actions))
    return kwargs
