"""Our own walk (`safemotion.walk/1`, `navigate.walk`) → a walk document (`safemotion.plan/1`), so that it
is verified whole — every embedded motion certified again, the joins and contact changes checked — instead
of each motion being judged by its library certificate (`walk_standing`).

Per step: its swing (single support on the step's support sole at `support_pose`), then its transfer
(double support: the support sole there, the arriving sole at `support_pose` ∘ the transfer's
`chain_target`, and the transfer's own split, its load ramp: `planner_load`). Each motion's portable
`splines` are taken as they are (phase time = motion time); the walk's `safety` is its first motion's task
safety (the margins its library was certified with).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import make_lsq_spline

from safemotion.errors import InvalidInput
from safemotion.io import FORMATS, check_kind
from safemotion.model.double_support import ramp_coefficients
from safemotion.trajectory.bspline import SplineBasis


def _pose(x: float, y: float, yaw: float) -> dict:
    return {"x": float(x), "y": float(y), "yaw": float(yaw)}


def arriving_pose(support_pose, chain_target) -> dict:
    """World pose of the arriving sole: the support sole's pose (x, y, yaw) ∘ the target (position, rotation
    row-major, in the support sole frame)."""
    x, y, yaw = (float(v) for v in support_pose)
    target = np.asarray(chain_target, float)
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = target[0], target[1]
    return _pose(x + c * px - s * py, y + s * px + c * py, yaw + math.atan2(target[6], target[3]))


def planner_load(motion: dict) -> dict | None:
    """A transfer's own split (`model.double_support`: the load ramp K(τ) on its arriving sole, in its
    spline basis) as a walk document's phase `load`: the B-spline on the motion's own knots (a least-squares
    fit that reproduces it, K living in that spline space); None for a single-support motion."""
    task = motion.get("task") or {}
    if task.get("phase") != "double":
        return None
    n = int((motion.get("parametrisation") or {})["n_coefficients"])
    ends = tuple(task.get("ends") or ("rest", "rest"))
    knots = np.asarray(motion["splines"][0]["knots"], float)
    tau = np.linspace(0.0, 1.0, 8 * knots.size)
    k = SplineBasis(n, ends).matrix(tau) @ ramp_coefficients(n, ends)
    fit = make_lsq_spline(tau * float(motion["duration"]), k, knots, 3)
    arriving = "left" if motion["support"] == "right" else "right"
    return {"sole": arriving, "knots": knots.tolist(), "coefficients": fit.c.tolist(), "degree": 3}


def _phase(motion: dict, t0: float, contacts: dict, joined: bool) -> dict:
    """The phase of one of our motions starting at walk time `t0` (s) on `contacts`; `joined`: q, q̇, q̈
    continue from the phase before."""
    phase = {"t0": t0, "t1": t0 + float(motion["duration"]), "contacts": contacts}
    phase["splines"] = dict(zip(motion["joints"], motion["splines"]))
    load = planner_load(motion)
    if load:
        phase["load"] = load
    if joined:
        phase["join"] = 2
    return phase


def from_walk(d: dict) -> dict:
    """The walk document of our walk `d` (module docstring)."""
    check_kind(d, "walk", "walk")
    phases, t = [], 0.0
    try:
        first = d["steps"][0]["swing"]["motion"]
        for entry in d["steps"]:
            support, pose = entry["support"], entry["support_pose"]
            swing, transfer = entry["swing"]["motion"], entry["transfer"]["motion"]
            other = "left" if support == "right" else "right"
            arrive = arriving_pose(pose, transfer["task"]["chain_target"])
            for motion, contacts in (
                (swing, {support: _pose(*pose)}),
                (transfer, {support: _pose(*pose), other: arrive}),
            ):
                phases.append(_phase(motion, t, contacts, joined=bool(phases)))
                t = phases[-1]["t1"]
    except (KeyError, TypeError, IndexError) as exc:
        raise InvalidInput(f"walk file is missing field {exc}") from None
    return {
        "format": FORMATS["plan"],
        "robot": first["robot"],
        "fixed_joints": first.get("fixed_joints") or {},
        "safety": (first.get("task") or {}).get("safety") or {},
        "phases": phases,
        "source": {"planner": "safemotion walk", "library": d.get("library")},
    }


def _compose(pose: dict, chain_target) -> dict:
    return arriving_pose((pose["x"], pose["y"], pose["yaw"]), chain_target)


def from_chain(motions: list[dict], origin=(0.0, 0.0, 0.0)) -> dict:
    """The walk document of a chain of our motions (`safemotion.motion/1` dicts, in order, e.g. the
    continuous gait's `library.gait.gait_walk`): the first motion's support sole at `origin` (x, y, yaw);
    each double-support motion places the other sole at its support's pose ∘ its `chain_target`; each
    single-support motion stands where its support sole is. Joins: q, q̇, q̈ (the chain shares end
    states)."""
    if not motions:
        raise InvalidInput("a chain of motions needs at least one motion")
    poses = {motions[0]["support"]: _pose(*origin)}
    phases, t = [], 0.0
    for i, m in enumerate(motions):
        support = m.get("support")
        if support not in poses:
            raise InvalidInput(f"motion {i} stands on the {support} sole, which no earlier motion placed")
        contacts = {support: poses[support]}
        task = m.get("task") or {}
        if task.get("phase") == "double":
            other = "left" if support == "right" else "right"
            poses[other] = contacts[other] = _compose(poses[support], task["chain_target"])
        phases.append(_phase(m, t, dict(contacts), joined=bool(phases)))
        t = phases[-1]["t1"]
    first = motions[0]
    return {
        "format": FORMATS["plan"],
        "robot": first["robot"],
        "fixed_joints": first.get("fixed_joints") or {},
        "safety": (first.get("task") or {}).get("safety") or {},
        "phases": phases,
        "source": {"planner": "safemotion chain of motions"},
    }
