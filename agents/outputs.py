"""Writing a run's files so that nothing is lost: atomic writes, and checkpoints listed in a manifest.

Every output is written to a temporary file in its folder and renamed over the final name, so a
killed run or a full disk never leaves a half-written ``metrics.json`` or a truncated model. The
checkpoints a run writes are listed with their SHA-256 in ``checkpoints/manifest.json``; ``--resume``
loads only those (a model zip is pickled code: never load one this run did not write).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)
MANIFEST = "manifest.json"


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that becomes ``path`` only if the block succeeds."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's files are private; outputs get the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: Path, data: Any, indent: int | None = 2) -> None:
    """Write ``data`` as JSON to ``path`` atomically (strict JSON: NaN and infinity become null)."""
    write_text(path, json_text(data, indent))


def json_text(data: Any, indent: int | None = 2) -> str:
    """``data`` as strict JSON (NaN and infinity become null)."""
    return json.dumps(finite_json(data), indent=indent, allow_nan=False)


def finite_json(data: Any) -> Any:
    """``data`` with every non-finite float replaced by None (strict JSON has no NaN)."""
    if isinstance(data, float) and not math.isfinite(data):
        return None
    if isinstance(data, dict):
        return {k: finite_json(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite_json(v) for v in data]
    return data


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class CheckpointManifest:
    """The checkpoints one run wrote (``checkpoints/manifest.json``): name, timesteps and SHA-256."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.path = self.folder / MANIFEST
        self.entries: list[dict[str, Any]] = []
        if self.path.exists():
            try:
                self.entries = list(json.loads(self.path.read_text())["checkpoints"])
            except (ValueError, KeyError, TypeError) as err:
                raise ValueError(f"{self.path} is not a checkpoint manifest of train.py ({err})") from None

    def save(self, save: Callable[[Path], None], timesteps: int, prefix: str) -> Path:
        """Write a checkpoint with ``save(tmp_path)`` atomically, then list it."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{prefix}_{timesteps}_steps.zip"
        with atomic_path(path) as tmp:
            save(tmp)
        self.entries = [e for e in self.entries if e["file"] != path.name]
        self.entries.append({"file": path.name, "timesteps": int(timesteps), "sha256": sha256(path)})
        write_json(self.path, {"checkpoints": self.entries})
        return path

    def newest_first(self) -> Iterator[Path]:
        """Listed checkpoints, newest first, that exist and match their hash (others are skipped, with a warning)."""
        listed = {e["file"] for e in self.entries}
        for stray in sorted(p.name for p in self.folder.glob("*.zip") if p.name not in listed):
            log.warning("ignoring %s: not in %s (train.py loads only checkpoints it wrote)", stray, self.path)
        for e in sorted(self.entries, key=lambda e: e["timesteps"], reverse=True):
            path = self.folder / e["file"]
            if not path.exists():
                log.warning("checkpoint %s is missing; trying an older one", path)
            elif sha256(path) != e["sha256"]:
                log.warning("checkpoint %s does not match its hash (truncated or changed); trying an older one", path)
            else:
                yield path
