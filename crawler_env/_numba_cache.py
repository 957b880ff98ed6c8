"""Where numba keeps the compiled kernels (``cache=True``): beside the sources, else numba's user
cache. A read-only install with no writable home has neither, and numba then refuses to define the
kernels ("cannot cache function ...: no locator available") at import; this module gives such an
install a temporary cache folder instead, with a warning, before any kernel is defined.

Numba unpickles a cache index before it checks that the index belongs to the current source, so an
index left by another version of the kernels (an upgrade in place, or an edit that moves a kernel to
a line another one held) that names a type which no longer exists makes the first call fail with an
``AttributeError``; ``prune_stale_indexes`` removes such indexes at import.

Numba also checks only a kernel's own source file before it loads the kernel, where a kernel holds the
machine code of every kernel it calls, from any module: ``prune_outdated`` drops the cached code of a
kernel that calls another module's kernels once that module's file is newer."""

from __future__ import annotations

import os
import pickle
import tempfile
import warnings
from pathlib import Path


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def _user_cache() -> Path:
    from numba.misc.appdirs import AppDirs  # numba's own: the folder its user-wide locator uses

    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def ensure_cache() -> Path | None:
    """Point numba at a temporary cache folder when neither of its own can be written.

    Returns the folder chosen, or None when numba's own locators will do (or ``NUMBA_CACHE_DIR``
    is set: the user decided)."""
    if os.environ.get("NUMBA_CACHE_DIR") or _writable(Path(__file__).parent / "__pycache__") or _writable(_user_cache()):
        return None
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    folder = Path(tempfile.gettempdir()) / f"crawler_env-numba-cache-{uid}"
    if not _writable(folder):
        folder = Path(tempfile.mkdtemp(prefix="crawler_env-numba-cache-"))
    import numba

    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    numba.config.CACHE_DIR = str(folder)
    warnings.warn(
        f"crawler_env: neither the package folder nor numba's user cache is writable; compiled kernels are "
        f"cached in {folder} (set NUMBA_CACHE_DIR to choose a folder)",
        RuntimeWarning,
        stacklevel=3,
    )
    return folder


ensure_cache()


def _readable_index(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            pickle.load(f)  # numba's version
            pickle.loads(f.read())  # (source stamp, overloads): names the kernels' types
        return True
    except Exception:  # noqa: BLE001  any index numba itself could not read is one to drop
        return False


def prune_stale_indexes(dispatcher) -> list[Path]:
    """Remove the cache indexes (and their data files) of ``dispatcher``'s source file that do not
    unpickle with the current source, so that numba recompiles instead of failing on them.

    Args:
        dispatcher: any ``njit(cache=True)`` function of the module (its cache folder is the module's).

    Returns:
        The files removed.
    """
    cache = getattr(dispatcher, "_cache", None)
    folder = getattr(cache, "cache_path", None)
    if folder is None or not Path(folder).is_dir():
        return []
    stem = Path(dispatcher.py_func.__code__.co_filename).stem
    removed = []
    for index in Path(folder).glob(f"{stem}.*.nbi"):
        if not _readable_index(index):
            removed += _remove_entry(index)
    return removed


def _remove_entry(index: Path) -> list[Path]:
    """Delete a cache index and its data files (``<index name>.<n>.nbc``); the files it could delete."""
    removed = []
    for path in [index, *index.parent.glob(index.name[: -len(".nbi")] + ".*.nbc")]:
        try:
            path.unlink()
            removed.append(path)
        except OSError:
            pass
    return removed


def prune_outdated(dispatcher, sources: list[str]) -> list[Path]:
    """Remove ``dispatcher``'s cache index (and its data files) where one of ``sources`` was modified after
    the index was written, so that numba recompiles it with their current kernels.

    Args:
        dispatcher: an ``njit(cache=True)`` function that calls kernels of the modules ``sources``.
        sources: those modules' files.

    Returns:
        The files removed.
    """
    try:
        index = Path(dispatcher._cache._cache_file._index_path)  # numba's own name for the index
        written = index.stat().st_mtime
        newest = max(Path(source).stat().st_mtime for source in sources)
    except (AttributeError, OSError, ValueError):  # nothing cached yet, or numba's internals moved
        return []
    return _remove_entry(index) if newest > written else []
