"""An animated GIF of a motion or walk for places where HTML is not shown (a README, a paper): the
URDF's visual boxes, cylinders, spheres and meshes (their convex hulls) placed by Pinocchio (the same
geometry and placements as the 3D viewer), projected orthographically and drawn back to front by
Pillow, shaded by their facing.

Why not MuJoCo's offscreen renderer: it needs an EGL or OSMesa OpenGL context, which a headless machine
often lacks, and our MJCF carries only the contact geometry. Why not matplotlib's 3D axes (used before):
they redraw every axis, tick and label per frame, 0.1 s a frame; this draws a frame in a few ms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from PIL import Image, ImageDraw
from scipy.spatial import ConvexHull, QhullError

from safemotion.atomic import atomic_path
from safemotion.errors import InvalidInput
from safemotion.report.viewer3d import Placed, base_placement
from safemotion.robot.load import Robot

FRAMES_MAX = 60  # a single motion, slowed to fit (4 s at FPS)
FRAMES_WALK = 120  # a walk: ~6 frames per motion, at most this
FPS = 15
SIZE = 480  # px, square
ELEVATION, AZIMUTH = np.radians(20.0), np.radians(-60.0)  # the view (matplotlib's convention)
BODY, EDGE = np.array([184, 189, 204]), (77, 77, 90)
GRID, FLOOR_LINE, TEXT = (215, 215, 215), (44, 160, 44), (30, 30, 30)
_CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
_CUBE_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
_RING = np.linspace(0.0, 2 * np.pi, 13)[:-1]
_LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def _local_faces(obj: pin.GeometryObject) -> list[np.ndarray]:
    """Polygons of one visual shape in its own frame (m), as stacks (n, k, 3) of n k-gons. A mesh is drawn
    as its convex hull, its vertices first merged on a grid of a sixth of its size (≈ 100 triangles a
    link: the silhouette, not the detail)."""
    shape = obj.geometry
    kind = type(shape).__name__
    if kind == "Box":
        return [(_CUBE * np.asarray(shape.halfSide))[_CUBE_FACES]]
    if kind == "Cylinder":
        r, h = shape.radius, shape.halfLength
        ring = np.c_[r * np.cos(_RING), r * np.sin(_RING)]
        bottom, top = np.c_[ring, np.full(len(ring), -h)], np.c_[ring, np.full(len(ring), h)]
        sides = np.stack([bottom, np.roll(bottom, 1, axis=0), np.roll(top, 1, axis=0), top], axis=1)
        return [np.stack([bottom, top]), sides]
    if kind == "Sphere":
        r = shape.radius  # an octahedron: enough at this scale
        v = r * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
        return [np.stack([v[[a, b, c]] for a in (0, 1) for b in (2, 3) for c in (4, 5)])]
    if kind.startswith("BVHModel"):
        points = np.asarray(shape.vertices(), float) * np.asarray(obj.meshScale, float)
        if len(points) < 4 or not np.all(np.isfinite(points)):
            return []
        try:
            points = points[ConvexHull(points).vertices]
            cell = float(np.ptp(points, axis=0).max()) / 6
            _, first = np.unique(np.round(points / cell), axis=0, return_index=True)
            merged = points[first]
            return [merged[ConvexHull(merged).simplices]]
        except QhullError:  # flat or degenerate: nothing to draw
            return []
    return []


def _view_box(
    first: list[np.ndarray], floor: list[np.ndarray] | None, pieces: list[Placed]
) -> tuple[np.ndarray, float]:
    """(centre (3,) m, half side m) of the floor square in view: the robot's first polygons and the
    floor's, or for a walk (several pieces) the whole path of its poses."""
    pts = np.vstack(first + [np.c_[f, np.zeros(len(f))] for f in floor or []])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(0.3, float((hi - lo).max()) / 2 + 0.05)
    if len(pieces) > 1:  # a walk: the whole path in view
        xy = np.vstack([p.pose[:2] for p in pieces])
        centre[:2] = (xy.min(axis=0) + xy.max(axis=0)) / 2
        half = max(half, float(np.ptp(xy, axis=0).max()) / 2 + 0.2)
    return centre, half


class _Camera:
    """Orthographic projection of world points (m) to pixels, looking from (ELEVATION, AZIMUTH); the box
    centre ± half in x, y and 0 to `top` in z (m) fills the image."""

    def __init__(self, centre: np.ndarray, half: float, top: float) -> None:
        ce, se, ca_, sa = np.cos(ELEVATION), np.sin(ELEVATION), np.cos(AZIMUTH), np.sin(AZIMUTH)
        self.eye = np.array([ce * ca_, ce * sa, se])  # towards the viewer
        self.right = np.array([-sa, ca_, 0.0])
        self.up = np.cross(self.eye, self.right)
        corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (0.0, top)])
        corners[:, :2] += centre[:2]
        flat = np.c_[corners @ self.right, corners @ self.up]
        lo, hi = flat.min(axis=0), flat.max(axis=0)
        self.scale = 0.9 * SIZE / float((hi - lo).max())
        self.offset = (lo + hi) / 2

    def pixels(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float)
        return np.c_[
            SIZE / 2 + self.scale * (p @ self.right - self.offset[0]),
            SIZE / 2 - self.scale * (p @ self.up - self.offset[1]),
        ]

    def depth(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, float) @ self.eye


def _grid_step(half: float) -> float:
    """A round floor-grid spacing (m) giving 4 to 10 lines across the view."""
    return next(s for s in (0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0) if 2 * half / s <= 10)


def _background(camera: _Camera, centre: np.ndarray, half: float, floor: list[np.ndarray] | None) -> Image:
    """The floor: a labelled grid (its spacing stated) and the floor polygons outlined in green."""
    image = Image.new("RGB", (SIZE, SIZE), "white")
    draw = ImageDraw.Draw(image)
    step = _grid_step(half)
    lo, hi = centre[:2] - half, centre[:2] + half
    for axis in (0, 1):
        for v in np.arange(np.ceil(lo[axis] / step) * step, hi[axis] + 1e-9, step):
            a, b = np.array([lo[0], lo[1], 0.0]), np.array([hi[0], hi[1], 0.0])
            a[axis] = b[axis] = v
            draw.line([tuple(p) for p in camera.pixels(np.vstack([a, b]))], fill=GRID, width=1)
            label = camera.pixels((a if axis == 0 else b)[None])[0]
            draw.text(
                tuple(label + (-10, 4) if axis == 0 else label + (4, -6)), f"{round(v, 6) + 0.0:g}", fill=TEXT
            )
    draw.text((8, SIZE - 16), f"floor grid {step * 100:g} cm (x, y in m)", fill=TEXT)
    for poly in floor or []:
        ring = np.c_[np.vstack([poly, poly[:1]]), np.zeros(len(poly) + 1)]
        draw.line([tuple(p) for p in camera.pixels(ring)], fill=FLOOR_LINE, width=2)
    return image


def _shades(polygons: list[np.ndarray]) -> np.ndarray:
    """(P, 3) uint8: the body colour lit by _LIGHT according to each face's normal (either side)."""
    p = np.stack([poly[:3] for poly in polygons])
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    norm = np.linalg.norm(n, axis=1)
    light = np.where(norm > 0, np.abs(n @ _LIGHT) / np.maximum(norm, 1e-300), 0.5)
    return (BODY[None, :] * (0.6 + 0.4 * light[:, None])).astype(np.uint8)


def _frame(background: Image, camera: _Camera, polygons: list[np.ndarray], text: str) -> Image:
    """One frame: the polygons drawn back to front over the floor, `text` on top; a primitive's faces
    outlined, a hull's triangles not (their edges would blacken a small link)."""
    image = background.copy()
    draw = ImageDraw.Draw(image)
    sizes = np.array([len(p) for p in polygons])
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    points = np.vstack(polygons)
    pixels = camera.pixels(points).tolist()
    depth = np.add.reduceat(camera.depth(points), starts) / sizes
    shades = _shades(polygons).tolist()
    for k in np.argsort(depth):
        corners = [tuple(v) for v in pixels[starts[k] : starts[k] + sizes[k]]]
        draw.polygon(corners, fill=tuple(shades[k]), outline=EDGE if sizes[k] > 3 else tuple(shades[k]))
    draw.text((8, 8), text, fill=TEXT)
    return image.quantize(colors=64, method=Image.Quantize.FASTOCTREE)


def write_gif(
    robot: Robot, pieces: list[Placed], path: Path, floor: list[np.ndarray] | None = None, title: str = ""
) -> Path:
    """Write `path` (GIF, ≤ FRAMES_MAX frames at FPS, played at the speed that fits them) atomically.
    `floor`: world polygons ((k, 2) m) drawn on the floor (support polygons, footprints, obstacles)."""
    model = robot.pin_model
    data = model.createData()
    visual = robot.visual_geometry()
    gdata = visual.createData()
    local = [_local_faces(obj) for obj in visual.geometryObjects]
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
        for stacks, placement in zip(local, gdata.oMg):
            for stack in stacks:
                out.extend(stack @ placement.rotation.T + placement.translation)
        return out

    first = polygons(0.0)
    if not all(np.all(np.isfinite(f)) for f in first):
        raise InvalidInput(f"the robot's visual geometry is not finite at t = 0 (joints {q[idx].tolist()})")
    centre, half = _view_box(first, floor, pieces)
    camera = _Camera(centre, half, top=1.05 * float(np.vstack(first)[:, 2].max()))
    background = _background(camera, centre, half, floor)
    frames = [_frame(background, camera, polygons(float(t)), f"{title}  t = {t:.3f} s") for t in times]
    with atomic_path(Path(path)) as tmp:
        frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / FPS), loop=0
        )
    return Path(path)
