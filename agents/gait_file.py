"""``gait.json``: a learned gait complete enough to rebuild its crawler, and the loader that does.

The file holds the env id and keywords, the action, the context, the gait space's physical
parameters (masses, friction, period, ...), the decoded schedules sampled at the solver's steps,
and the exact arrays the solver integrates (``SampledCrawler.to_dict``: loads, friction per
contact and step, slip offsets, positions). ``load_gait`` rebuilds the crawler from those arrays
alone, without the env, and ``SavedGait.limit_cycle()`` reproduces the recorded velocity exactly.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crawler_env import LimitCycle, limit_cycles
from crawler_env.sampled import SampledCrawler

FORMAT = "crawler_env.gait/1"
UNITS = {
    "t": "s",
    "links_m": "m",
    "xi_m": "m",
    "stretch": "dx/dxi (body stretch, 1 = rest)",
    "grips": "fraction of full friction, at mid-step",
    "context.slope": "rad (positive: uphill)",
    "context.friction_scale": "-",
    "context.mass_scale": "-",
    "guaranteed_velocity": "m/s",
    "velocity_range": "m/s",
    "sampled": "SI: s, kg, N, m/s, N s/m, m (see crawler_env.sampled.SampledCrawler)",
}


def gait_record(env_id: str, env_kwargs: dict, task, action: np.ndarray, context: np.ndarray, velocity_range) -> dict[str, Any]:
    """The JSON-ready content of ``gait.json`` for one gait of ``task`` in ``context``."""
    space = task.space
    a = np.asarray(action, dtype=float).reshape(-1)
    ctx = np.asarray(context, dtype=float).reshape(3)
    return {
        "format": FORMAT,
        "env": env_id,
        "env_kwargs": env_kwargs,
        "action": a.tolist(),
        "context": dict(zip(("slope", "friction_scale", "mass_scale"), ctx.tolist())),
        "gait_space": {"type": type(space).__name__, **_plain(dataclasses.asdict(space))},
        "n_steps": task.n_steps,
        "guaranteed_velocity": float(velocity_range[0]),
        "velocity_range": [float(v) for v in velocity_range],
        "schedules": task.decode(a).to_dict(),
        "sampled": task.sample(a, ctx).to_dict(),
        "units": UNITS,
    }


def _plain(d: dict) -> dict:
    return json.loads(json.dumps(d, default=lambda o: o.tolist() if hasattr(o, "tolist") else repr(o)))


@dataclass(frozen=True)
class SavedGait:
    """A gait read back from ``gait.json``.

    Attributes:
        env, env_kwargs: the env it was learned on.
        action: shape (d,).
        context: ``[slope, friction_scale, mass_scale]``, shape (3,).
        guaranteed_velocity, velocity_range: as recorded, m/s.
        sampled: the crawler the solver integrates (one gait), rebuilt from the file's arrays.
        record: the whole file.
    """

    env: str
    env_kwargs: dict
    action: np.ndarray
    context: np.ndarray
    guaranteed_velocity: float
    velocity_range: tuple[float, float]
    sampled: SampledCrawler
    record: dict

    def limit_cycle(self) -> LimitCycle:
        """The gait's limit cycles solved again from the saved arrays (``velocity_range`` reproduces the file's)."""
        return limit_cycles(self.sampled, self.record["n_steps"], strict=False)[0]

    def task(self):
        """The env's task rebuilt from the id and keywords (needs the env registered: ``import crawler_env``)."""
        import gymnasium as gym

        return gym.make(self.env, **self.env_kwargs).unwrapped.task


def load_gait(path: str | Path) -> SavedGait:
    """Read ``gait.json`` written by ``train.py``.

    Raises:
        ValueError: for a file that is not a gait file of this format.
    """
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{path} is not a {FORMAT} gait file")
    ctx = data["context"]
    return SavedGait(
        env=data["env"],
        env_kwargs=data["env_kwargs"],
        action=np.asarray(data["action"], dtype=float),
        context=np.array([ctx["slope"], ctx["friction_scale"], ctx["mass_scale"]], dtype=float),
        guaranteed_velocity=float(data["guaranteed_velocity"]),
        velocity_range=tuple(data["velocity_range"]),
        sampled=SampledCrawler.from_dict(data["sampled"]),
        record=data,
    )
