"""The robot moving in 3D, as a self-contained page: meshcat's viewer (three.js) driven through
Pinocchio's `MeshcatVisualizer` from the URDF's visual geometry, recorded without a server.

Why meshcat: it is the viewer Pinocchio and Drake both drive, it ships its whole viewer as one
JavaScript file (`meshcat/viewer/dist/main.min.js`, three.js inside) and its scene is a list of msgpack
commands — so a page that replays those commands needs no server and no network. We record the commands
Pinocchio sends (a `window` whose `send` keeps them) and inline them, base64, into the page.

World frame (m): x forward, y left, z up; a single motion stands its support sole frame at the origin,
a walk uses the scene's world (each motion placed by its support sole's pose).
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import msgpack
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from pinocchio.visualize import MeshcatVisualizer

from safemotion.errors import InvalidModel
from safemotion.robot.load import Robot
from safemotion.trajectory.motion import Motion

VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
FLOOR_Z = 0.0005  # lines drawn this far above the floor so the grid does not hide them (m)


class _Recorder:
    """A meshcat window that keeps every command instead of sending it to a server."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        self.commands.append(msgpack.packb(command.lower(), default=_ext))


def _ext(obj):
    """meshcat's typed arrays (umsgpack.Ext) for msgpack's C packer: the same bytes as umsgpack's, 20x
    faster (a 20-step walk's 3 MB scene: 0.05 s instead of 1 s)."""
    if isinstance(obj, umsgpack.Ext):
        return msgpack.ExtType(obj.type, obj.data)
    raise TypeError(f"{type(obj).__name__} is not in meshcat's command encoding")


@dataclass(frozen=True)
class Placed:
    """A motion standing in the world: its support sole frame at `pose` (x, y, yaw; m, rad), starting at
    `t0` (s) of the whole animation."""

    motion: Motion
    pose: np.ndarray
    t0: float


def planar(pose) -> pin.SE3:
    """The placement of a frame lying flat on the floor at (x, y, yaw)."""
    x, y, yaw = (float(v) for v in pose)
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, 0.0]))


def to_world(pose, xyz: np.ndarray) -> np.ndarray:
    """(n, 3) points from a sole frame placed at `pose` to the world."""
    m = planar(pose)
    return np.asarray(xyz, float) @ m.rotation.T + m.translation


def base_placement(robot: Robot, data: pin.Data, q: np.ndarray, piece: Placed) -> pin.SE3:
    """The floating base (world) that stands the piece's support sole frame at its pose, the leg joints
    at `q`'s values."""
    model = robot.pin_model
    q = q.copy()
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3.Identity())
    pin.framesForwardKinematics(model, data, q)
    return planar(piece.pose) * data.oMf[model.getFrameId(robot.sole_frame(piece.motion.support))].inverse()


class Scene3D:
    """A recorded meshcat scene: the robot (URDF visuals), decorations and one animation clip."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._window = _Recorder()
        self.viewer = meshcat.Visualizer(window=self._window)
        try:
            visual = pin.buildGeomFromUrdf(
                robot.pin_model, robot.urdf_path, pin.GeometryType.VISUAL, package_dirs=robot.package_dirs
            )
        except Exception as exc:  # Pinocchio's own text names the bad element
            raise InvalidModel(f"cannot read the visual geometry of {robot.urdf_path!r}: {exc}") from exc
        if not visual.geometryObjects:
            raise InvalidModel(f"{robot.urdf_path!r} has no <visual> geometry to draw")
        self._visual = visual
        self._pin = MeshcatVisualizer(robot.pin_model, visual, visual)
        self._pin.initViewer(viewer=self.viewer)
        self._pin.loadViewerModel(
            rootNodeName="robot", visual_color=[0.78, 0.78, 0.82, 0.55]
        )  # see-through: the floor marks show
        self._pin.displayCollisions(False)
        self._pin.displayVisuals(True)
        self._ghost = None
        self.viewer["/Axes"].set_property("visible", False)
        self.duration = 0.0
        self.frames = 0

    # decorations (world frame, m) -------------------------------------------------------------------
    def line(self, name: str, xyz: np.ndarray, colour: int, loop: bool = False, width: float = 2.0) -> None:
        points = np.asarray(xyz, float).T.astype(np.float32)
        kind = mg.LineLoop if loop else mg.Line
        self.viewer["decor"][name].set_object(
            kind(mg.PointsGeometry(points), mg.LineBasicMaterial(color=colour, linewidth=width))
        )

    def outline(self, name: str, xy: np.ndarray, colour: int, z: float = FLOOR_Z) -> None:
        xy = np.asarray(xy, float)
        self.line(name, np.c_[xy, np.full(len(xy), z)], colour, loop=True)

    def polygon(
        self, name: str, xy: np.ndarray, colour: int, z: float = FLOOR_Z, opacity: float = 0.5
    ) -> None:
        """A filled convex polygon lying on the floor (its vertices in order, world xy, m)."""
        xy = np.asarray(xy, float)
        vertices = np.c_[xy, np.full(len(xy), z)]
        faces = np.array([[0, k, k + 1] for k in range(1, len(xy) - 1)])
        self.viewer["decor"][name].set_object(
            mg.TriangularMeshGeometry(vertices, faces),
            mg.MeshBasicMaterial(color=colour, opacity=opacity, transparent=opacity < 1, side=2),
        )

    def sphere(self, name: str, centre, radius: float, colour: int, opacity: float = 1.0) -> None:
        node = self.viewer["decor"][name]
        node.set_object(
            mg.Sphere(radius), mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1)
        )
        node.set_transform(pin.SE3(np.eye(3), np.asarray(centre, float)).homogeneous)

    def box(self, name: str, centre, size, yaw: float, colour: int, opacity: float = 0.6) -> None:
        node = self.viewer["decor"][name]
        node.set_object(
            mg.Box([float(s) for s in size]),
            mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1),
        )
        node.set_transform(pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.asarray(centre, float)).homogeneous)

    # the animation ----------------------------------------------------------------------------------
    def simulated(self, times: np.ndarray, base_pose: np.ndarray, q: np.ndarray) -> None:
        """Draw a second, orange robot following a physics replay: `times` (n,) s, `base_pose` (n, 7) the
        free base (x, y, z, qw, qx, qy, qz; world), `q` (n, 12) the leg joints. Animated by `animate`."""
        self._ghost = MeshcatVisualizer(self.robot.pin_model, self._visual, self._visual)
        self._ghost.initViewer(viewer=self.viewer)
        self._ghost.loadViewerModel(rootNodeName="simulated", visual_color=[1.0, 0.55, 0.1, 0.45])
        self._ghost.displayCollisions(False)
        self._ghost.displayVisuals(True)
        self._ghost_track = (np.asarray(times, float), np.asarray(base_pose, float), np.asarray(q, float))

    def animate(
        self,
        pieces: list[Placed],
        marker: tuple[np.ndarray, np.ndarray] | None = None,
        rate_hz: float = 100.0,
    ) -> None:
        """One clip of every piece back to back, sampled at `rate_hz` (clip time = motion time, s);
        `marker` = (times (n,) s, points (n, 3) world): a small sphere that follows them (the ZMP); the
        replay robot of `simulated`, if any, at the nearest recorded instant."""
        model = self.robot.pin_model
        data = model.createData()
        idx = [model.joints[model.getJointId(j)].idx_q for j in self.robot.leg_joints]
        end = max(p.t0 + p.motion.duration for p in pieces)
        times = np.arange(0.0, end + 0.5 / rate_hz, 1.0 / rate_hz)
        times[-1] = min(times[-1], end)
        if marker is not None:
            self.viewer["decor"]["marker"].set_object(
                mg.Sphere(0.006), mg.MeshLambertMaterial(color=0xD62728)
            )
            mark = np.stack([np.interp(times, marker[0], marker[1][:, k]) for k in range(3)], axis=1)
        anim = Animation(default_framerate=rate_hz)
        q = pin.neutral(model)
        for i, t in enumerate(times):
            piece = next((p for p in pieces if t <= p.t0 + p.motion.duration + 1e-12), pieces[-1])
            local = min(max(t - piece.t0, 0.0), piece.motion.duration)
            q[idx] = piece.motion.trajectory.q(np.array([local]))[0]
            q[:7] = pin.SE3ToXYZQUAT(base_placement(self.robot, data, q, piece))
            with anim.at_frame(self.viewer, i) as frame:
                self._pin.viewer = frame
                self._pin.display(q)
                if marker is not None:
                    frame["decor"]["marker"].set_transform(pin.SE3(np.eye(3), mark[i]).homogeneous)
                if self._ghost is not None:
                    ts, base, joints = self._ghost_track
                    k = min(int(np.searchsorted(ts, t)), len(ts) - 1)
                    qs = q.copy()
                    qs[:3], qs[3:7] = base[k, :3], np.r_[base[k, 4:7], base[k, 3]]  # Pinocchio: x, y, z, w
                    qs[idx] = joints[k]
                    self._ghost.viewer = frame
                    self._ghost.display(qs)
        self._pin.viewer = self.viewer
        if self._ghost is not None:
            self._ghost.viewer = self.viewer
        self.viewer.set_animation(anim, play=True, repetitions=1_000_000)
        self.duration, self.frames = float(end), len(times)

    def camera(self, target, eye) -> None:
        """Look at `target` from `eye` (both world, m): the scene is shifted so the target sits at
        meshcat's orbit centre (its origin)."""
        target, eye = np.asarray(target, float), np.asarray(eye, float)
        shift = pin.SE3(np.eye(3), -target).homogeneous
        for node in ("robot", "decor", "simulated"):
            self.viewer[node].set_transform(shift)
        self.viewer["/Grid"].set_transform(pin.SE3(np.eye(3), np.array([0.0, 0.0, -target[2]])).homogeneous)
        dx, dy, dz = eye - target  # the camera node is in three.js's y-up frame: (x, z, −y)
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])

    def floor(self, centre, size) -> None:
        """A light floor tile (world, m) under the scene so outlines on the floor stand out."""
        self.box(
            "floor", [centre[0], centre[1], -0.0015], [size[0], size[1], 0.003], 0.0, 0xF2F2F2, opacity=1.0
        )

    def page(self, title: str, speed: float) -> str:
        """The viewer page: meshcat with its commands, and a play/pause/scrub bar played at `speed` × real
        time (a 0.2 s step is shown slowed down)."""
        commands = ",".join(f'"{base64.b64encode(c).decode()}"' for c in self._window.commands)
        return VIEWER_PAGE.format(
            title=html.escape(title),
            js=VIEWER_JS.read_text(),
            commands=commands,
            duration=self.duration,
            speed=speed,
        )


VIEWER_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0; overflow: hidden; font: 13px sans-serif}}
#meshcat-pane {{width: 100vw; height: 100vh}}
#bar {{position: absolute; left: 8px; bottom: 8px; right: 8px; display: flex; gap: 8px; align-items: center;
  background: rgba(255,255,255,.85); padding: 4px 8px; border-radius: 4px}}
#scrub {{flex: 1}}</style></head>
<body><div id="meshcat-pane"></div>
<div id="bar"><button id="play">pause</button>\
<input id="scrub" type="range" min="0" max="{duration}" step="0.001"
 value="0"><span id="clock"></span><label>speed <select id="speed"><option>0.1</option><option>0.25</option>
<option>0.5</option><option>1</option></select></label></div>
<script>{js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
for (const c of [{commands}]) {{
  const s = atob(c), u = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
  viewer.handle_command_bytearray(u);
}}
const animator = viewer.animator, T = {duration}, play = document.getElementById("play"),
      scrub = document.getElementById("scrub"), clock = document.getElementById("clock"),
      speed = document.getElementById("speed");
function setSpeed(v) {{ animator.mixer.timeScale = v; speed.value = String(v); }}
setSpeed({speed});
speed.onchange = () => setSpeed(parseFloat(speed.value));
play.onclick = () => {{ if (animator.playing) {{ animator.pause(); play.textContent = "play"; }}
                        else {{ animator.play(); play.textContent = "pause"; }} }};
scrub.oninput = () => {{ animator.pause(); play.textContent = "play"; \
animator.seek(parseFloat(scrub.value)); }};
function motionTime() {{ const a = animator.actions[0]; return a ? a.time : 0; }}
(function tick() {{ const t = motionTime(); if (animator.playing) scrub.value = t;
  clock.textContent = "t = " + t.toFixed(3) + " s of " + T.toFixed(3) + " s"; \
requestAnimationFrame(tick); }})();
</script></body></html>
"""
