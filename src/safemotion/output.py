"""A command's output folder (`-o`), all or nothing: the files are written into a staging folder next to the
target and moved into place only when the command succeeds; on any failure (an error, a full disk,
Ctrl-C) the staging folder is removed and the target is as it was.

    with staged(args.output) as out:   # refuses at once an existing file or an uncreatable folder
        write_document(out / "motion.json", "motion", …)
        print(final(out / "motion.json"))   # the path the file will have

A new target is the staging folder renamed (one atomic step); into an existing one, each file is moved
(each atomically; the staging folder is made inside the target when its parent is not writable). The
few files the reports read back from their output folder (`CARRIED`) are copied into the staging folder
first. A `staged` inside another one on the same folder (a command calling another) writes straight into
the outer staging folder.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from safemotion.errors import InvalidInput

CARRIED = ("simulation.json", "footsteps.png")  # read back by the reports from their output folder
_ACTIVE: dict[Path, Path] = {}  # staging folder → its target


def final(path: str | Path) -> Path:
    """Where `path`, inside an active staging folder, will be once its command succeeds (else `path`)."""
    path = Path(path)
    for stage, target in _ACTIVE.items():
        try:
            return target / path.resolve().relative_to(stage)
        except ValueError:
            continue
    return path


def check_output(target: str | Path) -> Path:
    """`target` resolved, if it is a folder or can be created: an existing file, or a path under a file or
    an unwritable folder, is `InvalidInput` naming it."""
    target = Path(target).expanduser().resolve()
    if target.exists() and not target.is_dir():
        raise InvalidInput(f"output {str(target)!r} is an existing file; expected a folder (new or existing)")
    ancestor = target
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InvalidInput(f"cannot create output folder {str(target)!r}: {str(ancestor)!r} is a file")
    try:  # the first folder to create goes there: can it?
        os.rmdir(tempfile.mkdtemp(prefix=".safemotion-probe-", dir=ancestor))
    except OSError as exc:
        raise InvalidInput(
            f"cannot create output folder {str(target)!r} in {str(ancestor)!r}: {exc.strerror or exc}"
        ) from None
    return target


def _make_parents(folder: Path) -> list[Path]:
    """Create `folder` and its missing parents; the ones created, deepest first."""
    made = []
    for p in [folder, *folder.parents]:
        if p.exists():
            break
        made.append(p)
    for p in reversed(made):
        p.mkdir()
    return made


@contextmanager
def staged(target: str | Path) -> Iterator[Path]:
    """The staging folder of `target` (module docstring); moved into place when the block ends without
    error."""
    if final(target) != Path(target):  # already inside a staging folder: its command owns the move
        yield Path(target)
        return
    target = check_output(target)
    made: list[Path] = []
    try:
        made = _make_parents(target.parent)
        prefix = f".{target.name or 'output'}.staging-"
        try:
            stage = Path(tempfile.mkdtemp(prefix=prefix, dir=target.parent))
        except OSError:
            if not target.is_dir():
                raise
            stage = Path(tempfile.mkdtemp(prefix=prefix, dir=target))  # the parent is not writable: inside it
        umask = os.umask(0)
        os.umask(umask)
        stage.chmod(0o777 & ~umask)  # mkdtemp makes 0700; the output folder is for others to read too
    except OSError as exc:
        _remove_empty(made)
        raise InvalidInput(f"cannot create output folder {str(target)!r}: {exc.strerror or exc}") from None
    _ACTIVE[stage] = target
    done = False
    try:
        if target.is_dir():
            for name in CARRIED:
                if (target / name).is_file():
                    shutil.copy2(target / name, stage / name)
        yield stage
        _commit(stage, target)
        done = True
    finally:
        del _ACTIVE[stage]
        shutil.rmtree(stage, ignore_errors=True)
        if not done:
            _remove_empty(made)


def _commit(stage: Path, target: Path) -> None:
    try:
        if not target.exists():
            os.rename(stage, target)
            return
        for root, _, files in os.walk(stage):
            dest = target / Path(root).relative_to(stage)
            dest.mkdir(exist_ok=True)
            for name in files:
                os.replace(Path(root) / name, dest / name)
    except OSError as exc:
        raise InvalidInput(f"cannot move the outputs into {str(target)!r}: {exc.strerror or exc}") from None


def _remove_empty(folders: list[Path]) -> None:
    for p in folders:  # deepest first
        try:
            p.rmdir()
        except OSError:
            break
