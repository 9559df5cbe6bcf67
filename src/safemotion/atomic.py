"""Files written all at once: a unique temporary file next to the target, renamed over it on success.

Readers — other processes included — see the old file or the new one, never half of one; two writers of
one path never share a temporary name (the cost-to-go cache once did: two cold `walk` runs crashed)."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


@contextmanager
def atomic_path(path: str | Path, mode: int = 0o666) -> Iterator[Path]:
    """A fresh temporary path beside `path` (same suffix, for tools that go by it) to write the whole file to;
    renamed onto `path` when the block ends without error, removed otherwise. `mode` before the umask."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, mode & ~umask)  # mkstemp makes 0600; our files are for others to read too
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
