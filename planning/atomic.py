"""Atomic file writes: a temporary file in the same folder, flushed to disk, then renamed
over the target, so a crash or a full disk never leaves half a file behind (session
folders, plans, scenes, camera files and reports are all written this way)."""

from __future__ import annotations

import errno
import json
import os
import tempfile
from pathlib import Path

# the process's umask, read once (os.umask can only be read by setting it): the files get
# the permissions a plain open() would give them, not mkstemp's owner-only 0600
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically, creating the folder if needed."""
    p = Path(path)
    if p.is_dir():  # named here: the rename would fail naming the temporary file
        raise IsADirectoryError(errno.EISDIR, "a folder, not a file", str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    write_bytes_atomic(path, text.encode(encoding))


def write_json_atomic(path: str | os.PathLike[str], data: object) -> None:
    """Write ``data`` as JSON (indent 1, trailing newline) to ``path`` atomically."""
    write_text_atomic(path, json.dumps(data, indent=1) + "\n")
