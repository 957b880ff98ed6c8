"""Population methods beyond one process: a population scored in sub-batches by Ray actors.

Each actor holds the env's ``GaitTask`` and solves its whole sub-batch in one compiled call
(``GaitTask.evaluate``): a gait costs ~0.1-0.2 ms, far below Ray's per-task overhead, so the
population is never sent one gait per task. The rewards are those of the local batched solve,
bit for bit (each gait's solve does not depend on its batch), so CMA-ES or random search with a
``RayPopulationScorer`` follows exactly the local run for the same seed::

    from agents import CMAESBaseline
    from agents.distributed import RayPopulationScorer

    with RayPopulationScorer("crawler_env/DiscreteGait-v0", actors=4) as scorer:
        cma = CMAESBaseline("crawler_env/DiscreteGait-v0", popsize=256, scorer=scorer).learn(65_536)

Ray is an optional extra (``pip install -e ".[ray]"``); ``address`` joins a cluster.
"""

from __future__ import annotations

import numpy as np


def _scorer_actor():
    import ray

    @ray.remote
    class _GaitScorer:
        """A Ray actor holding one env's task: scores whole sub-batches in one batched solve."""

        def __init__(self, env_id: str, env_kwargs: dict, numba_threads: int):
            import gymnasium as gym
            import numba

            import crawler_env  # registers the ids in the actor's process

            crawler_env.set_interpret_seconds(0.0)  # a population's sub-batches: compile at once
            numba.set_num_threads(max(1, min(numba_threads, numba.config.NUMBA_NUM_THREADS)))
            self.task = gym.make(env_id, **env_kwargs).unwrapped.task

        def score(self, actions: np.ndarray, contexts: np.ndarray) -> np.ndarray:
            return self.task.evaluate(actions, contexts).reward

    return _GaitScorer


class RayPopulationScorer:
    """Score populations of gaits on ``actors`` Ray actors, one contiguous sub-batch each.

    Args:
        env_id: a registered id (``crawler_env/...``).
        env_kwargs: the env's keywords.
        actors: number of actors (each takes ``cpus_per_actor`` CPUs of the Ray cluster).
        address: a Ray cluster to join; None starts (or reuses) a local one.
        cpus_per_actor: CPUs reserved per actor, also its numba thread count.
        min_batch: sub-batches are never smaller (fewer actors are used for small populations).
    """

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict | None = None,
        actors: int = 2,
        address: str | None = None,
        cpus_per_actor: int = 1,
        min_batch: int = 8,
    ):
        import ray

        if actors < 1 or cpus_per_actor < 1 or min_batch < 1:
            raise ValueError("actors, cpus_per_actor and min_batch must be >= 1")
        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, log_to_driver=False, configure_logging=False)
        cls = _scorer_actor().options(num_cpus=cpus_per_actor)
        self.actors = [cls.remote(env_id, env_kwargs or {}, cpus_per_actor) for _ in range(actors)]
        self.min_batch = min_batch

    def __call__(self, actions: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        """Rewards of gaits ``actions`` (B, d) in ``contexts`` (B, 3), shape (B,)."""
        import ray

        a, c = np.asarray(actions, dtype=float), np.asarray(contexts, dtype=float)
        parts = max(1, min(len(self.actors), len(a) // self.min_batch))
        bounds = np.linspace(0, len(a), parts + 1).astype(int)
        futures = [self.actors[k].score.remote(a[i:j], c[i:j]) for k, (i, j) in enumerate(zip(bounds[:-1], bounds[1:]))]
        return np.concatenate(ray.get(futures)) if futures else np.empty(0)

    def close(self) -> None:
        """Stop the actors (the Ray cluster itself stays up)."""
        import ray

        for actor in self.actors:
            ray.kill(actor)
        self.actors = []

    def __enter__(self) -> RayPopulationScorer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
