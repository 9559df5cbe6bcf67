"""Recursive Newton–Euler over the re-rooted tree, in CasADi SX (docs/DESIGN.md decision 1).

Featherstone's algorithm with Pinocchio's conventions: spatial vectors [linear; angular] expressed in
each body's own frame; the root (support foot) is fixed, and gravity enters as a root acceleration −g.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from safemotion.robot.tree import Placement, SupportTree


def _const(a: np.ndarray) -> ca.SX:
    return ca.SX(ca.DM(np.asarray(a, dtype=float)))


def rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation matrix about a unit `axis` by `angle` (rad); exact zeros kept for a coordinate axis."""
    c, s = ca.cos(angle), ca.sin(angle)
    x, y, z = (float(v) for v in axis)
    k = _const([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    if sorted(abs(v) for v in (x, y, z)) == [0.0, 0.0, 1.0]:
        i = int(np.argmax(np.abs(axis)))
        r = ca.SX.eye(3)
        j, m = (i + 1) % 3, (i + 2) % 3  # cyclic, so that r[j, m] = −sin
        sign = float(np.sign(axis[i]))
        r[j, j], r[m, m] = c, c
        r[j, m], r[m, j] = -sign * s, sign * s
        return r
    return ca.SX.eye(3) + s * k + (1 - c) * ca.mtimes(k, k)


@dataclass
class Frame:
    """A symbolic rigid transform x_parent = R x_child + p."""

    R: ca.SX
    p: ca.SX

    @staticmethod
    def const(placement: Placement) -> "Frame":
        return Frame(_const(placement.rotation), _const(placement.translation))

    def __mul__(self, other: "Frame") -> "Frame":
        return Frame(ca.mtimes(self.R, other.R), ca.mtimes(self.R, other.p) + self.p)


def _motion_to_child(f: Frame, v: ca.SX, w: ca.SX):
    """Express a spatial motion (v at parent origin, ω; parent frame) in the child frame of f."""
    rt = f.R.T
    return ca.mtimes(rt, v + ca.cross(w, f.p)), ca.mtimes(rt, w)


def _force_to_parent(f: Frame, force: ca.SX, moment: ca.SX):
    fp = ca.mtimes(f.R, force)
    return fp, ca.mtimes(f.R, moment) + ca.cross(f.p, fp)


def _inertia_times(mass, com, inertia, v: ca.SX, w: ca.SX):
    """Spatial inertia (at the body origin) times a motion (v, ω): momentum-like force (f, n). mass, com
    (body frame) and inertia (about the CoM) are numbers or SX (an uncertain model's parameters)."""
    c = com if isinstance(com, ca.SX) else _const(com)
    i = inertia if isinstance(inertia, ca.SX) else _const(inertia)
    lin = mass * (v + ca.cross(w, c))
    return lin, ca.mtimes(i, w) + ca.cross(c, lin)


@dataclass
class RneaResult:
    tau: list  # per leg joint index: SX scalar, N·m
    root_force: ca.SX  # ground on support foot, support sole (world) frame, at its origin, N
    root_moment: ca.SX  # N·m
    world: list  # per body: Frame world←body
    velocity: list  # per body: (v, ω) spatial velocity in body frame


def rnea(
    tree: SupportTree,
    q: ca.SX,
    dq: ca.SX,
    ddq: ca.SX,
    inertial: dict | None = None,
    external: dict | None = None,
) -> RneaResult:
    """Joint torques and ground wrench for the fixed-support tree; q, dq, ddq are (12,) SX in leg order.
    `inertial` maps body names (and the root's) to (mass, com, inertia) replacing the tree's own;
    `external` maps body indices to a force and moment (body frame, at its origin) applied *on* the body
    (e.g. the ground on the other foot in double support)."""
    external = external or {}
    inertial = inertial or {}
    own = {b.name: (b.mass, b.com, b.inertia) for b in tree.bodies}
    own[tree.root_name] = (tree.root_mass, tree.root_com, tree.root_inertia)
    params = {name: inertial.get(name, value) for name, value in own.items()}
    world_root = Frame.const(tree.world_from_root)
    g_root = ca.mtimes(world_root.R.T, _const(-tree.gravity))  # root acceleration = −g (fixed base trick)
    zero = ca.SX.zeros(3)
    frames, world, vel, acc, forces = [], [], [], [], []
    for body in tree.bodies:
        qi = q[body.leg_index] * body.sign
        f = (
            Frame.const(body.before)
            * Frame(rotation(body.axis, qi), ca.SX.zeros(3))
            * Frame.const(body.after)
        )
        if body.parent < 0:
            vp, wp, ap, alp, wparent = zero, zero, g_root, zero, world_root
        else:
            vp, wp = vel[body.parent]
            ap, alp = acc[body.parent]
            wparent = world[body.parent]
        s_lin, s_ang = _const(body.motion_subspace[:3]), _const(body.motion_subspace[3:])
        qd, qdd = dq[body.leg_index], ddq[body.leg_index]
        v, w = _motion_to_child(f, vp, wp)
        a, al = _motion_to_child(f, ap, alp)
        v, w = v + s_lin * qd, w + s_ang * qd
        # a += v × (S q̇): motion cross product [ω × u + v × ψ; ω × ψ] with (u, ψ) = S q̇
        a = a + s_lin * qdd + ca.cross(w, s_lin * qd) + ca.cross(v, s_ang * qd)
        al = al + s_ang * qdd + ca.cross(w, s_ang * qd)
        frames.append(f)
        world.append(wparent * f)
        vel.append((v, w))
        acc.append((a, al))
        fl, fa = _inertia_times(*params[body.name], a, al)
        hl, ha = _inertia_times(*params[body.name], v, w)
        # force cross product v ×* h = [ω × h_l; ω × h_a + v × h_l]
        fe, me = external.get(len(forces), (zero, zero))
        forces.append([fl + ca.cross(w, hl) - fe, fa + ca.cross(w, ha) + ca.cross(v, hl) - me])

    tau = [None] * len(tree.bodies)
    root_f, root_n = _inertia_times(*params[tree.root_name], g_root, zero)
    for i in range(len(tree.bodies) - 1, -1, -1):
        body = tree.bodies[i]
        fl, fa = forces[i]
        s = body.motion_subspace
        tau[body.leg_index] = ca.dot(_const(s[:3]), fl) + ca.dot(_const(s[3:]), fa)
        pl, pa = _force_to_parent(frames[i], fl, fa)
        if body.parent < 0:
            root_f, root_n = root_f + pl, root_n + pa
        else:
            forces[body.parent][0] += pl
            forces[body.parent][1] += pa
    # Express the ground wrench in the support sole (world) frame, at its origin.
    force, moment = _force_to_parent(world_root, root_f, root_n)
    return RneaResult(tau=tau, root_force=force, root_moment=moment, world=world, velocity=vel)
