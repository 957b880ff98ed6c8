"""Hypothesis strategies for the env keywords of each gait space, away from the defaults (shared by the tests)."""

import gymnasium as gym
import numpy as np
from hypothesis import strategies as st

# what every gait space takes, then each kind's own
SPACE_KEYWORDS = dict(grip_min=st.floats(0.0, 0.9), period=st.floats(0.2, 2.0), n_steps=st.integers(16, 300))
CHAIN_KEYWORDS = st.fixed_dictionaries(
    dict(
        SPACE_KEYWORDS,
        n_masses=st.integers(2, 5),
        waveform=st.sampled_from(["smooth", "piecewise_linear"]),
        harmonics=st.integers(1, 3),
        grip_harmonics=st.integers(0, 2),
        knots=st.integers(2, 7),
        mu_forward=st.floats(0.05, 1.0),
        mu_backward=st.floats(0.05, 1.0),
    )
)
BODY_KEYWORDS = st.fixed_dictionaries(
    dict(SPACE_KEYWORDS, cells=st.integers(2, 30), max_amplitude=st.floats(0.05, 0.9), max_waves=st.floats(0.2, 3.0))
)


def keywords_for(env_id: str) -> st.SearchStrategy:
    """The keyword strategy of an env id's gait space."""
    return BODY_KEYWORDS if "Continuous" in env_id else CHAIN_KEYWORDS


def draw_task(data, env_id: str, slope_range: tuple[float, float]):
    """An env's task on drawn keywords, with slope and friction-scale ranges, and a generator from a drawn seed."""
    keywords = data.draw(keywords_for(env_id))
    task = gym.make(env_id, slope_range=slope_range, friction_scale_range=(0.7, 1.3), **keywords).unwrapped.task
    return task, np.random.default_rng(data.draw(st.integers(0, 2**16)))
