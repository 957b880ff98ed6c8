"""A read-only install with no writable home imports (numba's cache moves to a temporary folder), and a
cache index left by another version of the kernels is dropped instead of failing the first call."""

from __future__ import annotations

import os
import pickle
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


def test_a_cache_index_naming_a_type_the_kernels_no_longer_have_is_dropped(tmp_path):
    # numba unpickles an index before checking its source stamp: an index of an older version that
    # names a removed type (here a made-up ``Flow``) used to fail the first call with AttributeError
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = "from crawler_env import _kernels as K; print(K.table_width(3, 2)); print(K.table_width._cache.cache_path)"
    out = _python(code, env, tmp_path)
    assert out.returncode == 0, out.stderr
    width, folder = out.stdout.split()
    (index,) = Path(folder).glob("_kernels.table_width-*.nbi")
    import numba

    index.write_bytes(pickle.dumps(numba.__version__) + b"ccrawler_env._kernels\nFlow\n.")
    stale_data = index.with_name(index.name[: -len(".nbi")] + ".1.nbc")
    stale_data.write_bytes(b"stale")
    out = _python(code, env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [width, folder]
    assert stale_data.read_bytes() != b"stale"  # dropped with its index, then written anew
