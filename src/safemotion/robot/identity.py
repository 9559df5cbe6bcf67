"""What identifies a robot model: a hash of everything a motion's dynamics and limits depend on."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from safemotion.robot.load import Robot


def model_hash(robot: Robot) -> str:
    """SHA-256 (hex, 16 digits) of the URDF text, leg joints, fixed joints and their posture, soles (a sole's
    offset only when it has one), limits, friction, motor coefficient and collision radius: two robots with
    one hash give the same certificates."""
    urdf = Path(robot.urdf_path).read_bytes()
    facts = {
        "leg_joints": list(robot.leg_joints),
        "fixed_joints": {k: float(v) for k, v in robot.fixed_joints.items()},
        "soles": {
            f: {"frame": s["frame"], "x": list(s["x"]), "y": list(s["y"])}
            | ({"offset": [float(v) for v in s["offset"]]} if "offset" in s else {})
            for f, s in robot.soles.items()
        },
        "limits": {j: {k: float(v) for k, v in lim.items()} for j, lim in robot.limits.items()},
        "mu": float(robot.mu),
        "motor": float(robot.motor_coefficient),
        "radius": float(robot.collision_radius),
    }
    return hashlib.sha256(urdf + json.dumps(facts, sort_keys=True).encode()).hexdigest()[:16]
