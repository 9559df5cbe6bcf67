"""An animated GIF of a motion or walk for places where HTML is not shown (a README, a paper): the
URDF's visual boxes, cylinders and spheres drawn by matplotlib's 3D axes, placed by Pinocchio — the same
geometry and placements as the 3D viewer.

Why not MuJoCo's offscreen renderer: it needs an EGL or OSMesa OpenGL context, which a headless machine
often lacks (this one has no OSMesa and gets EGL only with Mesa installed), and our MJCF carries only the
contact geometry; matplotlib runs everywhere and draws the URDF's own visuals.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from safemotion.atomic import atomic_path
from safemotion.errors import InvalidInput  # noqa: E402
from safemotion.report.viewer3d import Placed, base_placement  # noqa: E402
from safemotion.robot.load import Robot  # noqa: E402

FRAMES_MAX = 60  # a single motion, slowed to fit (4 s at FPS)
FRAMES_WALK = 120  # a walk: ~6 frames per motion, at most this
FPS = 15
_CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
_CUBE_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
_RING = np.linspace(0.0, 2 * np.pi, 13)[:-1]


def _faces(shape, placement: pin.SE3) -> list[np.ndarray]:
    """World polygons (each (k, 3) m) of one visual shape."""
    kind = type(shape).__name__
    if kind == "Box":
        local = _CUBE * np.asarray(shape.halfSide)
        faces = [local[f] for f in _CUBE_FACES]
    elif kind == "Cylinder":
        r, h = shape.radius, shape.halfLength
        ring = np.c_[r * np.cos(_RING), r * np.sin(_RING)]
        bottom, top = np.c_[ring, np.full(len(ring), -h)], np.c_[ring, np.full(len(ring), h)]
        faces = [bottom, top] + [
            np.array([bottom[k], bottom[k - 1], top[k - 1], top[k]]) for k in range(len(ring))
        ]
    elif kind == "Sphere":
        r = shape.radius  # an octahedron: enough at this scale
        v = r * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
        faces = [v[[a, b, c]] for a in (0, 1) for b in (2, 3) for c in (4, 5)]
    else:
        return []
    return [f @ placement.rotation.T + placement.translation for f in faces]


def _view_box(
    first: list[np.ndarray], floor: list[np.ndarray] | None, pieces: list[Placed]
) -> tuple[np.ndarray, float]:
    """(centre (3,) m, half side m) of the cube in view: the robot's first polygons and the floor's, or
    for a walk (several pieces) the whole path of its poses."""
    pts = np.vstack(first + [np.c_[f, np.zeros(len(f))] for f in floor or []])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(0.3, float((hi - lo).max()) / 2 + 0.05)
    if len(pieces) > 1:  # a walk: the whole path in view
        xy = np.vstack([p.pose[:2] for p in pieces])
        centre[:2] = (xy.min(axis=0) + xy.max(axis=0)) / 2
        half = max(half, float(np.ptp(xy, axis=0).max()) / 2 + 0.2)
    return centre, half


def _figure(first: list[np.ndarray], floor: list[np.ndarray] | None, centre: np.ndarray, half: float):
    """(figure, the robot's Poly3DCollection drawn with `first`, the title text): 3D axes on the cube
    `centre` ± `half` (m, world frame, z from 0), the floor polygons outlined in green."""
    fig = plt.figure(figsize=(5, 5), dpi=80)
    ax = fig.add_subplot(projection="3d")
    body = Poly3DCollection(first, facecolor=(0.72, 0.74, 0.8), edgecolor=(0.3, 0.3, 0.35), linewidths=0.3)
    ax.add_collection3d(body, autolim=False)  # the limits are set below, from the whole scene
    for poly in floor or []:
        ring = np.vstack([poly, poly[:1]])
        ax.plot(ring[:, 0], ring[:, 1], np.zeros(len(ring)), color="tab:green", lw=1)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(0.0, 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    label = ax.set_title("")
    return fig, body, label


def write_gif(
    robot: Robot, pieces: list[Placed], path: Path, floor: list[np.ndarray] | None = None, title: str = ""
) -> Path:
    """Write `path` (GIF, ≤ FRAMES_MAX frames at FPS, played at the speed that fits them) atomically.
    `floor`: world polygons ((k, 2) m) drawn on the floor (support polygons, footprints, obstacles)."""
    model = robot.pin_model
    data = model.createData()
    visual = pin.buildGeomFromUrdf(model, robot.urdf_path, pin.GeometryType.VISUAL)
    gdata = visual.createData()
    idx = [model.joints[model.getJointId(j)].idx_q for j in robot.leg_joints]
    end = max(p.t0 + p.motion.duration for p in pieces)
    times = np.linspace(0.0, end, min(FRAMES_WALK, max(FRAMES_MAX, 6 * len(pieces))))
    q = pin.neutral(model)

    def polygons(t: float) -> list[np.ndarray]:
        piece = next((p for p in pieces if t <= p.t0 + p.motion.duration + 1e-12), pieces[-1])
        q[idx] = piece.motion.trajectory.q(np.array([min(max(t - piece.t0, 0.0), piece.motion.duration)]))[0]
        q[:7] = pin.SE3ToXYZQUAT(base_placement(robot, data, q, piece))
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, visual, gdata)
        out = []
        for obj, placement in zip(visual.geometryObjects, gdata.oMg):
            out += _faces(obj.geometry, placement)
        return out

    first = polygons(0.0)
    if not all(np.all(np.isfinite(f)) for f in first):
        raise InvalidInput(f"the robot's visual geometry is not finite at t = 0 (joints {q[idx].tolist()})")
    centre, half = _view_box(first, floor, pieces)
    fig, body, label = _figure(first, floor, centre, half)

    def frame(k: int):
        body.set_verts(polygons(float(times[k])))
        label.set_text(f"{title}  t = {times[k]:.3f} s")
        return body, label

    anim = FuncAnimation(fig, frame, frames=len(times), blit=False)
    path = Path(path)
    try:
        with (
            atomic_path(path) as tmp,
            np.errstate(over="ignore", invalid="ignore"),
        ):  # mplot3d's pane projection
            anim.save(tmp, writer=PillowWriter(fps=FPS))  # overflows harmlessly
    finally:
        plt.close(fig)
    return path
