"""Contextual evaluation: the held-out grid, per-context CMA-ES, the blind gait, the normalised score."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import crawler_env as ce
from agents.baselines import CMAESBaseline
from agents.contexts import context_grid, contextual_evaluation

ENV = "crawler_env/DiscreteGait-v0"
KW = {"slope_range": (0.0, 0.08), "friction_scale_range": (0.8, 1.2), "n_steps": 64}


class Table:
    """A policy that looks its action up by context (the oracle built from per-context CMA-ES)."""

    def __init__(self, contexts, actions):
        self.contexts, self.actions = np.asarray(contexts, np.float32), np.asarray(actions, np.float32)

    def predict(self, obs, deterministic=True):
        obs = np.atleast_2d(obs)
        idx = [int(np.argmin(np.abs(self.contexts - o).sum(axis=1))) for o in obs]
        return self.actions[idx], None


def test_grid_spans_the_ranges_and_skips_fixed_axes():
    task = gym.make(ENV, **KW).unwrapped.task
    grid = context_grid(task.ranges)
    assert grid.shape == (9, 3)
    np.testing.assert_allclose(np.unique(grid[:, 0]), [0.0, 0.04, 0.08])
    np.testing.assert_allclose(np.unique(grid[:, 1]), [0.8, 1.0, 1.2])
    assert np.all(grid[:, 2] == 1.0)


def test_oracle_scores_one_blind_gait_scores_below_and_optimum_is_a_real_limit_cycle():
    task = gym.make(ENV, **KW).unwrapped.task
    grid = context_grid(task.ranges, (3, 2, 1))
    best = [CMAESBaseline(ENV, KW, 0, context=c).learn(48).best_action for c in grid]
    oracle = contextual_evaluation(Table(grid, best), ENV, KW, budget=48, random_gaits=16, grid=grid)
    np.testing.assert_allclose(oracle.score, 1.0)
    assert oracle.mean_score == pytest.approx(1.0) and oracle.worst_score == pytest.approx(1.0)
    # the per-context optimum is the guaranteed velocity of a real limit cycle at that context
    for k, c in enumerate(grid):
        lc = ce.limit_cycles(task.space.sample(best[k], c, 64), 64, from_rest=False)
        assert oracle.optimum[k] == pytest.approx(lc.velocity_low[0] / task.space.velocity_unit, rel=1e-9)
    blind_action = CMAESBaseline(ENV, KW, 0).learn(48).best_action
    blind = contextual_evaluation(Table(grid, [blind_action] * len(grid)), ENV, KW, budget=48, random_gaits=16, grid=grid)
    np.testing.assert_allclose(blind.policy, blind.blind)
    assert blind.worst_score <= 1.0 and blind.mean_score < oracle.mean_score


def test_train_reports_the_contextual_evaluation_for_an_env_with_context_ranges(tmp_path):
    import train
    from agents.training import TrainOptions

    opts = TrainOptions(
        algo="cma", timesteps=64, out=str(tmp_path / "run"), progress_bar=False, env_kwargs=KW, context_budget=32, n_envs=4
    )
    metrics = train.train(opts)
    ctx = metrics["contextual"]
    assert len(ctx["contexts"]) == 9 and len(ctx["score"]) == 9 and ctx["budget"] == 32
    assert ctx["worst_score"] <= ctx["mean_score"]
    assert "held-out contexts" in train.summary(metrics)
    assert (tmp_path / "run" / "report.png").stat().st_size > 0


def test_the_blind_gait_is_the_optimum_at_the_nominal_context_only_and_both_readings_are_reported():
    # at the nominal context the blind gait and the per-context optimum are the same CMA-ES run, so
    # "beats the blind gait" there asks for CMA-ES's optimum itself; elsewhere the blind gait is worse
    task = gym.make(ENV, **KW).unwrapped.task
    grid = np.array([[0.0, 1.0, 1.0], [0.04, 1.0, 1.0], [0.08, 1.0, 1.0]])  # the middle one is the nominal
    best = [CMAESBaseline(ENV, KW, 0, context=c).learn(96).best_action for c in grid]
    nominal = int(np.argmin(np.abs(grid - task.ranges.nominal).sum(axis=1)))
    # the oracle everywhere but at the nominal context, where it plays a random gait
    worse = np.random.default_rng(3).uniform(-1, 1, task.dim).astype(np.float32)
    actions = [worse if k == nominal else a for k, a in enumerate(best)]
    report = contextual_evaluation(Table(grid, actions), ENV, KW, budget=96, random_gaits=16, grid=grid)
    np.testing.assert_array_equal(report.blind_is_optimum, np.arange(len(grid)) == nominal)
    assert report.policy[nominal] < report.blind[nominal]
    assert not report.beats_blind and report.beats_blind_elsewhere
    # a policy that loses to the blind gait off the nominal context fails both readings
    blind_action = CMAESBaseline(ENV, KW, 0).learn(96).best_action
    off = (nominal + 1) % len(grid)
    actions = [worse if k == off else blind_action for k in range(len(grid))]
    report = contextual_evaluation(Table(grid, actions), ENV, KW, budget=96, random_gaits=16, grid=grid)
    assert report.policy[off] < report.blind[off]
    assert not report.beats_blind and not report.beats_blind_elsewhere
