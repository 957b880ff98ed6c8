"""The kernels of another revision against these, in one process, on the same batches.

Loads ``git show REV:crawler_env/_kernels.py`` as a second module, points the Python layer
(``sampled``, ``limit_cycle``, ``solver``) at one set of kernels or the other, and alternates calls
of ``ce.limit_cycles`` (one thread). Prints the median and quartiles of the per-pair CPU-time ratios
new / old and checks that every call gives the same average velocities bit for bit. On a VM whose
speed drifts by 30% within minutes, pairs measured seconds apart are the comparison that holds.

    python benchmarks/ab_kernels.py [--old HEAD~1] [--pairs 15] [--work dry2000,strib40,body64]
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import inspect
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
# "this tree" is the script's own tree: from a worktree, an editable install elsewhere would otherwise be
# imported and measured against the old revision (both sides then the same code but the comparison named wrong)
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np
from timing import module_at  # benchmarks/timing.py (on sys.path)

import crawler_env as ce
from crawler_env import _kernels as new_kernels
from crawler_env.body_gaits import BodyGaitSpace
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.sampled import SampledCrawler, stack_sampled

ROOT = Path(ce.__file__).resolve().parent.parent
LAYERS = [importlib.import_module(f"crawler_env.{name}") for name in ("sampled", "limit_cycle", "solver")]
NEW_RAW = SampledCrawler.raw


def load_old(rev: str):
    """The kernels module of revision ``rev``, as ``crawler_env._kernels_old`` (its numba cache is its own file's)."""
    return _Adapted(module_at(rev, "_kernels"))


class _Adapted:
    """An older kernels module behind this tree's calls: before the thread pool (12c2e4e) the batch
    kernel took a block count and ``summarize`` returned a plain tuple."""

    def __init__(self, module) -> None:
        self._module = module

    def __getattr__(self, name: str):
        return getattr(self._module, name)

    def monotone_attractor_batch(self, searches, raw):
        kernel = self._module.monotone_attractor_batch
        if "blocks" in inspect.signature(getattr(kernel, "py_func", kernel)).parameters:
            return kernel(searches, raw, 1)  # one thread, as this harness runs
        return kernel(searches, raw)

    def summarize(self, raw):
        out = self._module.summarize(raw)
        return out if isinstance(out, new_kernels.Summary) else new_kernels.Summary(*out)


def use(kernels, batches) -> None:
    """Point the Python layer at ``kernels`` (and drop the batches' cached tables and summaries)."""
    for layer in LAYERS:
        layer.K = kernels
    if kernels is new_kernels:
        SampledCrawler.raw = NEW_RAW
    else:

        def raw(self):  # an older Raw may lack some of the markers
            return kernels.Raw(*(self._paths[n] if n in self._paths else getattr(self, n) for n in kernels.Raw._fields))

        SampledCrawler.raw = raw
    for s in batches:
        s.__dict__.pop("_summary", None)
        s.__dict__.pop("tables", None)


def workloads(names: list[str]) -> dict[str, SampledCrawler]:
    rng = np.random.default_rng(0)
    space = DiscreteGaitSpace()
    law = [ce.stribeck(0.5, 0.3, 0.02, c=0.01)] * 3

    def stribeck_chain():
        links = [ce.Fourier(0.5, 0.03, sin=(rng.uniform(0.004, 0.01),), cos=(rng.uniform(-0.005, 0.005),)) for _ in range(2)]
        return ce.DiscreteCrawler(masses=(1, 1, 1), friction=law, period=0.5, links=links)

    bodies = BodyGaitSpace(cells=24)
    make = {
        "dry2000": lambda: space.sample(rng.uniform(-1, 1, (2000, space.dim)), None, 512),
        "strib40": lambda: stack_sampled([stribeck_chain().sample(256) for _ in range(40)]),
        "body64": lambda: bodies.sample(rng.uniform(-1, 1, (64, bodies.dim))),
    }
    return {name: make[name]() for name in names}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", default="HEAD~1", help="the git revision to compare with")
    parser.add_argument("--pairs", type=int, default=15)
    parser.add_argument("--work", default="dry2000,strib40,body64")
    args = parser.parse_args()
    print(f"this tree: {ROOT}")
    old = load_old(args.old)
    batches = workloads(args.work.split(","))
    for name, batch in batches.items():
        for kernels in (new_kernels, old):  # compile (or load) both first
            use(kernels, batches.values())
            ce.limit_cycles(batch, strict=False)
        ratios = []
        for i in range(args.pairs):
            seconds, velocity = {}, {}
            for kernels in (new_kernels, old) if i % 2 == 0 else (old, new_kernels):
                use(kernels, batches.values())
                t = time.process_time()
                velocity[kernels] = ce.limit_cycles(batch, strict=False).average_velocity
                seconds[kernels] = time.process_time() - t
            if not np.array_equal(velocity[new_kernels], velocity[old], equal_nan=True):
                raise SystemExit(f"{name}: the kernels of {args.old} give other velocities")
            ratios.append(seconds[new_kernels] / seconds[old])
        q1, median, q3 = np.percentile(ratios, [25, 50, 75])
        spread = f"quartiles {q1:.3f}-{q3:.3f}, {args.pairs} pairs"
        print(f"{name}: CPU time this tree / {args.old}: median {median:.3f} ({spread}); identical results")
    use(new_kernels, batches.values())


if __name__ == "__main__":
    main()
