"""The document layer (DESIGN decision 13): every JSON file safemotion reads or writes is a document of one
kind, tagged `"format": "safemotion.<kind>/1"` (`FORMATS`) and described by the JSON Schema
`safemotion/schemas/<kind>.schema.json`. `read_document` reads one and names the kind it expected and the one
it got; `write_document` writes one atomically (`safemotion.atomic`, the one temporary-file-and-rename);
`write_text` and `write_bytes` write any other file the same way. Importable by every layer, importing none.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from safemotion.atomic import atomic_path
from safemotion.errors import InvalidInput

KINDS = (
    "motion",
    "scene",
    "footsteps",
    "walk",
    "library",
    "kick_atlas",
    "kick_box",
    "simulation",
    "rounds",
    "reachable",
    "robot",
    "plan",
)
FORMATS = {kind: f"safemotion.{kind}/1" for kind in KINDS}
# Read without a tag too: motions as portable splines and robot descriptions (written by people and other
# tools); simulation.json and an atlas build's box files written before they had one (read back by the
# reports and by a resumed build).
UNTAGGED = frozenset({"motion", "robot", "simulation", "kick_box"})
MAX_BYTES = 256 * 2**20  # a larger file is refused unparsed (the shipped atlas: 4 MB)


def check_kind(data: Any, kinds: str | Iterable[str], where: str) -> str:
    """Which of `kinds` the document `data` is: the one its `format` names or, untagged, the first of them
    read without a tag (`UNTAGGED`); else `InvalidInput`, "`where`: expected a safemotion.scene/1 file,
    got safemotion.motion/1"."""
    kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
    if not isinstance(data, dict):
        got = f"a JSON {type(data).__name__}"
    else:
        fmt = data.get("format")
        for kind in kinds:
            if fmt == FORMATS[kind] or ("format" not in data and kind in UNTAGGED):
                return kind
        got = (
            "no 'format' field"
            if "format" not in data
            else fmt
            if isinstance(fmt, str) and fmt.startswith("safemotion.")
            else f"format {fmt!r:.80}"
        )
    raise InvalidInput(f"{where}: expected a {' or '.join(FORMATS[k] for k in kinds)} file, got {got}")


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number JSON allows (write a finite number)")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number {text[:40]} is beyond the float range (|x| < 1.8e308)")
    return value


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > 308:
        raise ValueError(f"integer of {len(text.lstrip('-'))} digits is beyond the float range (|x| < 1e308)")
    return int(text)


def parse_document(raw: bytes, kinds: str | Iterable[str], where: str) -> dict:
    """The document in `raw` (UTF-8 JSON text), of one of `kinds` (`check_kind`). Malformed text, nesting
    too deep, NaN/Infinity literals, numbers beyond the float range and anything but an object are
    `InvalidInput` naming `where` (never a RecursionError or OverflowError)."""
    try:
        text = raw.decode("utf-8")
        data = json.loads(text, parse_constant=_no_constant, parse_int=_bounded_int)
        try:  # a float literal beyond the range reads as inf: json's C encoder finds one fast
            json.dumps(data, allow_nan=False)
        except ValueError:  # read again, number by number, to name it
            json.loads(text, parse_constant=_no_constant, parse_int=_bounded_int, parse_float=_finite_float)
    except RecursionError:
        raise InvalidInput(f"cannot read JSON file {where}: nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, the guards above
        raise InvalidInput(f"cannot read JSON file {where}: {exc}") from None
    if not isinstance(data, dict):
        raise InvalidInput(f"JSON file {where} must hold a JSON object, got a {type(data).__name__}")
    check_kind(data, kinds, where)
    return data


def read_document(path: str | Path, kinds: str | Iterable[str]) -> dict:
    """The document at `path`, of one of `kinds` (see `parse_document`); an unreadable file, or one over
    `MAX_BYTES`, is `InvalidInput` naming it."""
    where = repr(str(path))
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise InvalidInput(f"cannot read JSON file {where}: {exc}") from None
    if len(raw) > MAX_BYTES:
        raise InvalidInput(f"JSON file {where} is too large: over {MAX_BYTES / 2**20:g} MiB")
    return parse_document(raw, kinds, where)


def json_text(obj, **options) -> str:
    """`json.dumps(json_ready(obj), **options)`, by the C encoder alone when `obj` holds only finite
    numbers (the usual case: a motion file's ten thousand numbers are not walked in Python)."""
    try:
        return json.dumps(obj, allow_nan=False, default=_plain, **options)
    except ValueError:  # a non-finite float: written as a string
        return json.dumps(json_ready(obj), **options)


def _plain(obj):
    """A NumPy scalar as the Python number or bool it holds (json's `default`)."""
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def json_ready(obj):
    """`obj` as written to JSON: non-finite floats as strings ("inf", "nan"), tuples as lists."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    return obj


def write_document(path: str | Path, kind: str, data: dict[str, Any]) -> Path:
    """Write `data` as a document of `kind` to `path`, atomically: its `format` first (`data` tagged as
    another kind is refused), then its fields in order, indented by one, non-finite floats as strings."""
    tag = FORMATS[kind]
    if data.get("format", tag) != tag:
        raise ValueError(f"a {data.get('format')!r} document cannot be written as a {tag} file")
    return write_text(path, json_text({"format": tag, **data}, indent=1))


def write_text(path: str | Path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` atomically: readers see the old file or the new one, never part of one."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def schema(kind: str) -> dict:
    """The JSON Schema (draft 2020-12) of `kind`'s documents (`defs`: the pieces they share)."""
    return json.loads((resources.files("safemotion") / "schemas" / f"{kind}.schema.json").read_text("utf-8"))
