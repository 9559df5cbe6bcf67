"""The soles of a robot description: each a frame of the URDF, an optional offset from it, a rectangle.

`soles[foot]` = {"frame": a URDF frame (link or joint name), "x": (min, max), "y": (min, max)
[, "offset": (dx, dy, dz)]}: the rectangle (m) lies in the sole plane z = 0 of the sole frame, which is
`frame` itself or, with an `offset` (m, in `frame`'s axes), `frame` translated by it, axes unchanged —
for a URDF with no frame at the sole (the Unitree G1: its foot is `*_ankle_roll_link`, 35 mm above the
sole). The sole frame must have z along the sole's normal, pointing up out of the floor. A sole frame with
an offset is added to the Pinocchio model as `SOLE_FRAME.format(foot=…)`; `sole_model_frame` names it.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput, InvalidModel, UnknownFrame
from safemotion.robot.values import FEET, number

SOLE_FRAME = "safemotion_{foot}_sole"  # the frame added to the model for a sole given with an offset


def sole_model_frame(foot: str, sole: Mapping[str, object]) -> str:
    """The name, in the robot's Pinocchio model, of the frame of `foot`'s sole `sole` (checked)."""
    return SOLE_FRAME.format(foot=foot) if "offset" in sole else str(sole["frame"])


def _rectangle(foot: str, spec: Mapping) -> dict:
    """{"x": (min, max), "y": (min, max)} of a sole, refused unless min < 0 < max on both axes."""
    rect = {}
    for axis in ("x", "y"):
        pair = spec.get(axis)
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise InvalidInput(
                f"sole {foot!r} {axis} range must be a pair [min, max] (m, sole frame), got {pair!r}"
            )
        lo, hi = (number(v, f"sole {foot!r} {axis} range bound (m)") for v in pair)
        if not lo < 0 < hi:
            raise InvalidInput(
                f"sole {foot!r} {axis} range must be [min, max] with min < 0 < max (m, sole frame: a "
                f"rectangle of positive area around the sole frame's origin), got {pair!r}"
            )
        rect[axis] = (lo, hi)
    return rect


def _offset(foot: str, spec: Mapping) -> tuple[float, float, float] | None:
    """The sole's offset (m, in its frame's axes), or None when it has none."""
    value = spec.get("offset")
    if value is None:
        return None
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise InvalidInput(
            f"soles[{foot!r}].offset must be [dx, dy, dz] (m, in the frame's axes), got {value!r}"
        )
    return tuple(number(v, f"soles[{foot!r}].offset component (m)") for v in value)


def _sole(model: pin.Model, foot: str, spec, radius: float) -> dict:
    """One foot's sole checked: an object, an existing frame carried by a leg, a rectangle, an offset."""
    if not isinstance(spec, Mapping):
        raise InvalidInput(
            f"soles[{foot!r}] must be an object {{'frame': name, 'x': [min, max], 'y': [min, max]"
            f"[, 'offset': [dx, dy, dz]]}} (m, sole frame), got {spec!r}"
        )
    unknown = sorted(set(spec) - {"frame", "x", "y", "offset"})
    if unknown:
        raise InvalidInput(f"soles[{foot!r}] has unknown fields {unknown}; expected frame, x, y, offset")
    frame = spec.get("frame", "")
    if not isinstance(frame, str):
        raise InvalidInput(f"soles[{foot!r}].frame must be a frame name, got {frame!r}")
    if not model.existFrame(frame):
        raise UnknownFrame(frame, [f.name for f in model.frames])
    if model.frames[model.getFrameId(frame)].parentJoint < 2:
        raise InvalidModel(f"soles[{foot!r}].frame {frame!r} is not carried by a leg joint")
    rect = _rectangle(foot, spec)
    half_length = (rect["x"][1] - rect["x"][0]) / 2
    if radius <= half_length:
        raise InvalidInput(f"collision_radius {radius} m must exceed half the sole length {half_length} m")
    offset = _offset(foot, spec)
    return {"frame": frame, **rect, **({} if offset is None else {"offset": offset})}


def check_soles(model: pin.Model, soles: Mapping[str, Mapping[str, object]], radius: float) -> dict:
    """Both feet's soles checked against `model` (see module): {foot: {"frame", "x", "y"[, "offset"]}}."""
    out = {}
    for foot in FEET:
        if foot not in soles:
            raise InvalidInput(f"soles must describe both feet ('right', 'left'); missing {foot!r}")
        out[foot] = _sole(model, foot, soles[foot], radius)
    if sole_model_frame("right", out["right"]) == sole_model_frame("left", out["left"]):
        raise InvalidInput("the right and left soles must be different frames")
    return out


def add_sole_frames(model: pin.Model, soles: Mapping[str, Mapping[str, object]]) -> None:
    """Add to `model` the frame of each sole given with an offset (`SOLE_FRAME`), in place."""
    for foot, sole in soles.items():
        if "offset" not in sole:
            continue
        name = SOLE_FRAME.format(foot=foot)
        if model.existFrame(name):
            raise InvalidModel(f"the URDF already has a frame named {name!r}; safemotion adds that frame")
        base_id = model.getFrameId(str(sole["frame"]))
        base = model.frames[base_id]
        placement = base.placement * pin.SE3(np.eye(3), np.asarray(sole["offset"], float))
        model.addFrame(pin.Frame(name, base.parentJoint, base_id, placement, pin.FrameType.OP_FRAME))
