"""Write ``docs/api.md``, the API reference, from the docstrings (one section per public module).

python docs/make_api.py          # rewrite docs/api.md
python docs/make_api.py --check  # exit 1 if docs/api.md is out of date (the tests run this)
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import sys
from pathlib import Path

MODULES = [
    "crawler_env.schedules",
    "crawler_env.friction",
    "crawler_env.models",
    "crawler_env.sampled",
    "crawler_env.solver",
    "crawler_env.tiers",
    "crawler_env.limit_cycle",
    "crawler_env.gaits",
    "crawler_env.body_gaits",
    "crawler_env.tasks",
    "crawler_env.validation",
    "crawler_env.examples",
    "crawler_env.envs.gait_env",
    "crawler_env.envs.discrete_gait",
    "crawler_env.envs.continuous_gait",
    "crawler_env.envs.discrete_control",
    "crawler_env.envs.warmup",
    "agents.training",
    "agents.evaluation",
    "agents.convergence",
    "agents.closed_loop",
    "agents.contexts",
    "agents.gait_library",
    "agents.baselines",
    "agents.hyperparams",
    "agents.vec_env",
    "agents.gait_file",
    "agents.outputs",
    "agents.animation",
    "agents.report",
    "agents.zoo",
    "agents.sweep",
    "agents.distributed",
    "agents.policies",
]
OUT = Path(__file__).with_name("api.md")


def _public(module) -> list[tuple[str, object]]:
    names = getattr(module, "__all__", None)
    if names is None:
        names = [
            n for n, v in vars(module).items() if not n.startswith("_") and getattr(v, "__module__", None) == module.__name__
        ]
    return [
        (n, getattr(module, n)) for n in names if inspect.isclass(getattr(module, n)) or inspect.isfunction(getattr(module, n))
    ]


def _signature(obj) -> str:
    try:
        return str(inspect.signature(obj)).replace(" -> None", "")
    except (TypeError, ValueError):
        return "(...)"


def _doc(obj) -> str:
    """The docstring (a method's inherited one where it has none), its Markdown headings demoted below ours."""
    doc = inspect.getdoc(obj)
    if not doc:
        return "*(no docstring)*"
    return "\n".join("####" + line if line.startswith("#") else line for line in doc.splitlines())


def render() -> str:
    lines = [
        "# API reference",
        "",
        "Generated from the docstrings by `python docs/make_api.py` (the tests check it is current).",
        "Layers, data flowing one way: schedules, friction -> models -> sampled -> solver, limit_cycle",
        "-> gaits, body_gaits -> tasks -> envs -> agents -> train.py.",
        "",
    ]
    lines += [f"- [`{m}`](#{m.replace('.', '')})" for m in MODULES] + [""]
    for name in MODULES:
        module = importlib.import_module(name)
        lines += [f"## {name}", "", _doc(module), ""]
        for attr, obj in _public(module):
            kind = "class" if inspect.isclass(obj) else "def"
            lines += [f"### `{kind} {attr}{_signature(obj)}`", "", _doc(obj), ""]
            if inspect.isclass(obj):
                for meth, fn in vars(obj).items():
                    if meth.startswith("_") or not (
                        inspect.isfunction(fn) or isinstance(fn, (property, classmethod, staticmethod))
                    ):
                        continue
                    target = fn.fget if isinstance(fn, property) else getattr(fn, "__func__", fn)
                    sig = "" if isinstance(fn, property) else _signature(target)
                    inherited = getattr(obj, meth, None) if not isinstance(fn, property) else target
                    first = _doc(inherited if callable(inherited) else target).split("\n\n")[0].replace("\n", " ")
                    lines.append(f"- `{meth}{sig}`{' (property)' if isinstance(fn, property) else ''}: {first}")
                lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="fail if docs/api.md is out of date")
    text = render()
    if parser.parse_args().check:
        if not OUT.exists() or OUT.read_text() != text:
            print("docs/api.md is out of date: run python docs/make_api.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
