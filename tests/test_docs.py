"""The documentation runs as written: README snippets, the tutorial, the API reference is current,
and docs/outputs.md documents every key train.py writes."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


@pytest.mark.parametrize("k", range(len(python_blocks(ROOT / "README.md"))))
def test_readme_python_snippets_run_as_written(k):
    code = python_blocks(ROOT / "README.md")[k]
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]


def test_readme_set_up_is_two_commands_and_ci_runs_its_test_command():
    bash = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S)[0]
    commands = [line.split("#")[0].strip() for line in bash.splitlines() if line.split("#")[0].strip()]
    install = [c for c in commands if "pip install" in c]
    assert len(install) == 1 and "torch==2.13.0" in install[0] and ".[agents,dev]" in install[0]
    test_cmd = next(c for c in commands if "pytest" in c)
    assert test_cmd in (ROOT / ".ci" / "run").read_text()


def test_tutorial_reproduces_the_paper_and_checks_the_learned_gait():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import tutorial
    finally:
        sys.path.pop(0)
    out = tutorial.main(budget=32)
    assert out["drystar"]["alpha"] == pytest.approx(-1.0, abs=1e-9) and out["drystar"]["beta"] == pytest.approx(0.5, abs=1e-9)
    assert out["drystar"]["velocity_range"] == pytest.approx((-0.75, 0.75), abs=1e-9) and not out["drystar"]["unique"]
    assert out["default"]["unique"]
    learned = out["learned"]
    assert learned["reloaded_velocity"] == learned["guaranteed_velocity"] and learned["converges_regardless"]


def test_api_reference_is_current():
    done = subprocess.run([sys.executable, str(ROOT / "docs" / "make_api.py"), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_outputs_doc_names_every_metrics_key_and_file(tmp_path):
    import train
    from agents.training import RUN_FILES, TrainOptions

    doc = (ROOT / "docs" / "outputs.md").read_text()
    metrics = train.train(
        TrainOptions(
            algo="cma",
            timesteps=32,
            out=str(tmp_path / "r"),
            progress_bar=False,
            env_kwargs={"slope_range": [0, 0.05]},
            context_budget=16,
        )
    )
    missing = [k for k in metrics if f"`{k}`" not in doc]
    assert not missing, f"docs/outputs.md does not document {missing}"
    assert all(f"`{name}" in doc for name in RUN_FILES)
