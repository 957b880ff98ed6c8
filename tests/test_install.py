"""A read-only install with no writable home imports (numba's cache moves to a temporary folder)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import crawler_env

HERE = Path(__file__).parent


def _python(code: str, env: dict, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-W", "always", "-c", code]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300, cwd=cwd)


def test_read_only_install_without_writable_home_imports_with_a_temporary_cache(tmp_path):
    # root ignores permissions, so the harness makes the package folder and numba's user cache refuse
    # writes the way numba probes them (tempfile.TemporaryFile in the folder)
    from numba.misc.appdirs import AppDirs

    pkg = tmp_path / "site" / "crawler_env"
    shutil.copytree(Path(crawler_env.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    harness = tmp_path / "harness"
    harness.mkdir()
    shutil.copy(HERE / "data" / "readonly_sitecustomize.py", harness / "sitecustomize.py")
    user_cache = AppDirs(appname="numba", appauthor=False).user_cache_dir
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(
        PYTHONPATH=f"{harness}{os.pathsep}{pkg.parent}",
        RO_PREFIXES=f"{pkg.parent}:{user_cache}",
        TMPDIR=str(tmp_path / "tmp"),
    )
    (tmp_path / "tmp").mkdir()
    code = "import numba, crawler_env; print(crawler_env.__file__); print(repr(numba.config.CACHE_DIR))"
    out = _python(code, env, tmp_path)
    assert out.returncode == 0, out.stderr
    where, cache = out.stdout.split()
    assert where.startswith(str(pkg))
    assert cache.strip("'").startswith(str(tmp_path / "tmp")) and "crawler_env-numba-cache" in cache
    assert "compiled kernels are cached in" in out.stderr
    # with the harness off, the in-tree cache is used and nothing is said
    env.pop("RO_PREFIXES")
    out = _python(code, env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[1] == "''"
    assert "compiled kernels are cached in" not in out.stderr
