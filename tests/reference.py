"""Independent references computed with Pinocchio's own algorithms on the floating-base model."""

from __future__ import annotations

import glob
import os
import sys

import numpy as np
import pinocchio as pin

from safemotion.robot.load import Robot


def talos_urdf() -> str:
    for root in sys.path:
        hits = glob.glob(
            os.path.join(
                root, "cmeel.prefix/share/example-robot-data/robots/talos_data/robots/talos_reduced.urdf"
            )
        )
        if hits:
            return hits[0]
    raise FileNotFoundError(
        "example-robot-data's talos_reduced.urdf not found (pip install example-robot-data)"
    )


TALOS_LEGS = [f"leg_{s}_{i}_joint" for s in ("right", "left") for i in range(1, 7)]
TALOS_SOLES = {
    "right": {"frame": "right_sole_link", "x": (-0.10, 0.10), "y": (-0.065, 0.065)},
    "left": {"frame": "left_sole_link", "x": (-0.10, 0.10), "y": (-0.065, 0.065)},
}


def floating_state(robot: Robot, support: str, q, dq, ddq):
    """Floating-base (q, v, a) of the Pinocchio model with the support sole fixed at the world origin."""
    model = robot.pin_model
    data = model.createData()
    fid = model.getFrameId(robot.sole_frame(support))
    idx = {model.names[j]: (model.joints[j].idx_q, model.joints[j].idx_v) for j in range(2, model.njoints)}
    qf = pin.neutral(model)
    for i, name in enumerate(robot.leg_joints):
        qf[idx[name][0]] = q[i]
    pin.framesForwardKinematics(model, data, qf)
    base = data.oMf[fid].inverse()  # world = sole frame
    qf[:7] = pin.SE3ToXYZQUAT(base)
    vl, al = np.zeros(model.nv), np.zeros(model.nv)
    for i, name in enumerate(robot.leg_joints):
        vl[idx[name][1]], al[idx[name][1]] = dq[i], ddq[i]
    pin.computeJointJacobians(model, data, qf)
    pin.framesForwardKinematics(model, data, qf)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    vl[:6] = np.linalg.solve(jac[:, :6], -jac[:, 6:] @ vl[6:])
    pin.forwardKinematics(model, data, qf, vl, al)
    drift = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector  # with base acceleration 0
    al[:6] = np.linalg.solve(jac[:, :6], -drift)
    return model, data, qf, vl, al, fid, idx


def pinocchio_dynamics(robot: Robot, support: str, q, dq, ddq):
    """(tau (12,), wrench (6,) ground on support foot in the sole frame) from Pinocchio's RNEA."""
    model, data, qf, vf, af, fid, idx = floating_state(robot, support, q, dq, ddq)
    tau_full = pin.rnea(model, data, qf, vf, af)
    pin.computeJointJacobians(model, data, qf)
    pin.framesForwardKinematics(model, data, qf)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    # The ground wrench (sole frame) supplies the base's generalised force: J_baseᵀ f = τ_base.
    wrench = np.linalg.solve(jac[:, :6].T, tau_full[:6])
    tau = np.array([tau_full[idx[n][1]] for n in robot.leg_joints]) - np.array(
        [jac[:, idx[n][1]] @ wrench for n in robot.leg_joints]
    )
    return tau, wrench


def pinocchio_rnea_with_contact(robot: Robot, support: str, q, dq, ddq, wrench):
    """Full floating-base RNEA with `wrench` (ground on support foot, sole frame) as external force."""
    model, data, qf, vf, af, fid, idx = floating_state(robot, support, q, dq, ddq)
    frame = model.frames[fid]
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    fext[frame.parentJoint] = frame.placement.act(pin.Force(wrench[:3], wrench[3:]))
    tau_full = pin.rnea(model, data, qf, vf, af, fext)
    return tau_full[:6], np.array([tau_full[idx[n][1]] for n in robot.leg_joints])


def centroidal_wrench(robot: Robot, support: str, q, dq, ddq):
    """Ground wrench on the support foot at the sole origin, from the centroidal momentum rate."""
    model, data, qf, vf, af, fid, _ = floating_state(robot, support, q, dq, ddq)
    dh = pin.computeCentroidalMomentumTimeVariation(model, data, qf, vf, af)
    com = data.com[0]
    force = dh.linear - robot.mass * model.gravity.linear
    moment = dh.angular + np.cross(com, force)  # the world origin is the support sole origin
    return np.concatenate([force, moment]), com


def sole_points(robot: Robot, support: str, qs, point) -> np.ndarray:
    """(N, 3) a point fixed in the swing sole frame, in the support sole frame, for joint vectors qs (N, 12),
    by Pinocchio's forward kinematics of the URDF (no base: the relative placement of the two soles)."""
    model = robot.pin_model
    data = model.createData()
    swing = "left" if support == "right" else "right"
    f_support, f_swing = (
        model.getFrameId(robot.sole_frame(support)),
        model.getFrameId(robot.sole_frame(swing)),
    )
    idx = {model.names[j]: model.joints[j].idx_q for j in range(2, model.njoints)}
    out = []
    for q in np.atleast_2d(qs):
        qf = pin.neutral(model)
        for i, name in enumerate(robot.leg_joints):
            qf[idx[name]] = q[i]
        pin.framesForwardKinematics(model, data, qf)
        out.append((data.oMf[f_support].inverse() * data.oMf[f_swing]).act(np.asarray(point, float)))
    return np.array(out)
