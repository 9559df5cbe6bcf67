"""Kinematic tree re-rooted at a support sole: the foot is fixed on flat ground (docs/SPEC.md §2).

Bodies keep the frames Pinocchio gives them. Walking a joint from parent P to child C (placement
M = (R, p), axis a, angle q) backwards, from C to P, the transform is T_C←P = Rot(a, −q)·M⁻¹ and the
relative motion of P w.r.t. C is a rotation about the line (p, R·a) of P's frame with rate −q̇: its
motion subspace S = [p × (−R a); −R a] is constant in P's frame. q keeps the URDF's sign and the
torque τ = Sᵀ f keeps Pinocchio's sign (the subtree force on P is minus the one on C).
Spatial vectors are Pinocchio-ordered: [linear; angular].
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from safemotion.robot.load import Robot, check_foot

_SNAP = 1e-14


def snap(a: np.ndarray) -> np.ndarray:
    """Round entries within 1e-14 of 0 or ±1 to exactly that, so CasADi can simplify them away."""
    a = np.array(a, dtype=float)
    for v in (0.0, 1.0, -1.0):
        a[np.abs(a - v) < _SNAP] = v
    return a


@dataclass(frozen=True)
class Placement:
    """Rigid transform x_parent = rotation · x_child + translation (m)."""

    rotation: np.ndarray
    translation: np.ndarray

    @staticmethod
    def of(se3: pin.SE3) -> "Placement":
        return Placement(snap(se3.rotation), snap(se3.translation))

    def inverse(self) -> "Placement":
        return Placement(self.rotation.T.copy(), -self.rotation.T @ self.translation)


@dataclass(frozen=True)
class Body:
    """A body of the re-rooted tree and the joint to its new parent.

    T_parent←body(q) = before · Rot(axis, sign·q) · after, q = leg joint `leg_index`.
    `motion_subspace` (6,) is the joint's S in this body's frame. Inertia in this body's frame.
    """

    name: str
    parent: int  # index in SupportTree.bodies, -1 for the root's children is never used
    leg_index: int
    reversed: bool
    before: Placement
    axis: np.ndarray
    sign: float
    after: Placement
    motion_subspace: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # about the CoM, kg·m²


@dataclass(frozen=True)
class SupportTree:
    support: str
    root_name: str
    root_mass: float
    root_com: np.ndarray
    root_inertia: np.ndarray
    world_from_root: Placement  # world = support sole frame
    bodies: tuple[Body, ...]  # topological order: parents first; parent -1 = the root
    swing_body: int  # index in bodies of the swing foot's body
    swing_sole: Placement  # swing sole frame in the swing body's frame
    gravity: np.ndarray  # m/s², world frame


def _axis(model: pin.Model, data: pin.Data, j: int) -> np.ndarray:
    s = np.array(data.joints[j].S).reshape(6)
    return snap(s[3:] / np.linalg.norm(s[3:]))


def _breadth_first(model: pin.Model, root: int) -> tuple[list[int], dict[int, int]]:
    """(joint indices in breadth-first order from `root`, {joint: its parent in the re-rooted tree},
    the root's parent -1), walking the undirected tree of the model's joints 1…njoints-1."""
    neighbours: dict[int, list[int]] = {j: [] for j in range(1, model.njoints)}
    for j in range(2, model.njoints):
        neighbours[j].append(model.parents[j])
        neighbours[model.parents[j]].append(j)
    order, parent_of = [], {root: -1}
    queue = deque([root])
    while queue:
        b = queue.popleft()
        order.append(b)
        for n in neighbours[b]:
            if n not in parent_of:
                parent_of[n] = b
                queue.append(n)
    return order, parent_of


def _body(model: pin.Model, data: pin.Data, b: int, p: int, parent: int, leg_index: dict[str, int]) -> Body:
    """Body `b` of the re-rooted tree hung from `p` (model joint indices; `parent` is p's index in
    SupportTree.bodies): forward through joint b when p is b's model parent, else reversed through p."""
    if model.parents[b] == p:  # forward: original joint b
        joint, placement = b, Placement.of(model.jointPlacements[b])
        a = _axis(model, data, b)
        before, after, sign = placement, Placement(np.eye(3), np.zeros(3)), 1.0
        s = np.concatenate([np.zeros(3), a])
    else:  # reversed: original joint p, from its child p back to its parent b
        joint, placement = p, Placement.of(model.jointPlacements[p])
        a = _axis(model, data, p)
        before, after, sign = Placement(np.eye(3), np.zeros(3)), placement.inverse(), -1.0
        w = -placement.rotation @ a
        s = snap(np.concatenate([np.cross(placement.translation, w), w]))
    inertia = model.inertias[b]
    return Body(
        name=model.names[b],
        parent=parent,
        leg_index=leg_index[model.names[joint]],
        reversed=joint != b,
        before=before,
        axis=a,
        sign=sign,
        after=after,
        motion_subspace=s,
        mass=float(inertia.mass),
        com=snap(inertia.lever),
        inertia=np.array(inertia.inertia),
    )


def support_tree(robot: Robot, support: str) -> SupportTree:
    """Re-root the robot's leg model at the `support` ("right"/"left") sole frame."""
    check_foot(support)
    swing = "left" if support == "right" else "right"
    model = robot.pin_model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    leg_index = {name: i for i, name in enumerate(robot.leg_joints)}
    sole = model.frames[model.getFrameId(robot.sole_frame(support))]
    swing_sole = model.frames[model.getFrameId(robot.sole_frame(swing))]
    root = sole.parentJoint

    order, parent_of = _breadth_first(model, root)
    position = {b: i - 1 for i, b in enumerate(order)}  # root at -1
    bodies = [_body(model, data, b, parent_of[b], position[parent_of[b]], leg_index) for b in order[1:]]
    root_inertia = model.inertias[root]
    return SupportTree(
        support=support,
        root_name=model.names[root],
        root_mass=float(root_inertia.mass),
        root_com=snap(root_inertia.lever),
        root_inertia=np.array(root_inertia.inertia),
        world_from_root=Placement.of(sole.placement).inverse(),
        bodies=tuple(bodies),
        swing_body=position[swing_sole.parentJoint],
        swing_sole=Placement.of(swing_sole.placement),
        gravity=np.array(model.gravity.linear),
    )
