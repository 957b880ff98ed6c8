"""Test harness: folders under RO_PREFIXES refuse writes the way numba probes them (a temporary file),
as a read-only install with no writable home does; root cannot reproduce that with permissions."""

import os
import tempfile

_orig = tempfile.TemporaryFile
_ro = tuple(p for p in os.environ.get("RO_PREFIXES", "").split(":") if p)


def _temporary_file(*args, **kwargs):
    folder = str(kwargs.get("dir") or "")
    if folder and folder.startswith(_ro):
        raise PermissionError(13, "read-only (simulated)", folder)
    return _orig(*args, **kwargs)


tempfile.TemporaryFile = _temporary_file
