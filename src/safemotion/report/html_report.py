"""`report.html` of a motion or of a walk: the 3D scene built from the planner's own model (support
polygon, ZMP, swing sole path, kick ball, obstacles, footprints), the plots, the certificate table, the
solver record and, when `simulate` wrote `simulation.json` beside it, the replay against the plan."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from safemotion.certify.certificate import Certificate
from safemotion.io import read_document
from safemotion.model.evaluate import motion_values
from safemotion.report.page import certificate_table, facts, image, record, write_page
from safemotion.report.viewer3d import FLOOR_Z, Placed, Scene3D, to_world
from safemotion.robot.load import Robot
from safemotion.robot.workspace import Workspace
from safemotion.tasks.postures import sole_polygon
from safemotion.trajectory.motion import Motion

SAMPLES_PER_S = 400  # model evaluations drawn as lines (ZMP, swing path)
WALK_FRAMES = 800  # a walk's 3D clip: 50 frames a second, fewer past 16 s (the report's size grows with them)
COLOURS = {
    "support": 0x2CA02C,
    "zmp": 0xD62728,
    "swing": 0x1F77B4,
    "right": 0xD62728,
    "left": 0x1F77B4,
    "ball": 0xFF7F0E,
    "impact": 0x000000,
    "obstacle": 0x555555,
    "margin": 0x999999,
    "goal": 0x9467BD,
}


def _other(foot: str) -> str:
    return "left" if foot == "right" else "right"


def _yaw(rotation_row_major: np.ndarray) -> float:
    r = np.asarray(rotation_row_major).reshape(3, 3)
    return math.atan2(r[1, 0], r[0, 0])


def playback_speed(duration: float) -> float:
    """Slow a short motion down so it lasts about 3 s on screen (never faster than real time)."""
    for speed in (0.1, 0.25, 0.5):
        if duration / speed <= 4.0:
            return speed
    return 1.0


def draw_pieces(
    scene: Scene3D, robot: Robot, pieces: list[Placed], polygons: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Support polygons (unless `polygons` is False: a walk's would cover each other), footprints, swing
    paths and the ZMP line of every piece (world). Returns the ZMP (times (n,) s, points (n, 3) m) for
    the animated marker."""
    workspace = Workspace(robot)  # one evaluator per model of the pieces
    zmp_t, zmp_p = [], []
    for i, piece in enumerate(pieces):
        m = piece.motion
        t = np.linspace(0.0, m.duration, max(20, int(m.duration * SAMPLES_PER_S)))
        v = motion_values(robot, m, t, workspace)
        corners = sole_polygon(robot, m.support)
        if (m.task or {}).get("phase") == "double":
            target = np.asarray(m.task["chain_target"], float)
            arriving = sole_polygon(
                robot, _other(m.support), target[0], target[1], float(math.atan2(target[6], target[3]))
            )
            corners = np.vstack([corners, arriving])
            corners = corners[ConvexHull(corners).vertices]
        else:
            swing = _other(m.support)
            for end, k in (("start", 0), ("end", -1)):
                sole = sole_polygon(robot, swing, *v["swing_position"][k, :2], _yaw(v["swing_rotation"][k]))
                scene.outline(
                    f"p{i}_swing_{end}", to_world(piece.pose, np.c_[sole, np.zeros(4)])[:, :2], COLOURS[swing]
                )
            scene.line(f"p{i}_swing_path", to_world(piece.pose, v["swing_position"]), COLOURS["swing"])
        world = to_world(piece.pose, np.c_[corners, np.zeros(len(corners))])[:, :2]
        if polygons:
            scene.polygon(f"p{i}_support", world, COLOURS["support"], z=2 * FLOOR_Z, opacity=0.35)
        zmp = to_world(piece.pose, np.c_[v["zmp"], np.full(len(t), 0.0)])
        zmp[:, 2] = 3 * FLOOR_Z
        zmp_t.append(piece.t0 + t)
        zmp_p.append(zmp)
    zt, zp = np.concatenate(zmp_t), np.concatenate(zmp_p)
    scene.line("zmp", zp, COLOURS["zmp"], width=3)
    return zt, zp


def _kick_decor(scene: Scene3D, motion: Motion) -> list[tuple[str, str]]:
    task = motion.task or {}
    impact, par = task.get("impact"), task.get("parameters") or task  # a file's task keeps them at its top
    if not impact or "ball_diameter_m" not in par:
        return []
    r = par["ball_diameter_m"] / 2
    target = np.asarray(impact["target_support_sole_m"], float)
    centre = np.array([target[0] + math.sqrt(r * r - (par["h_m"] - r) ** 2), target[1], r])
    scene.sphere("ball", centre, r, COLOURS["ball"], opacity=0.8)
    scene.sphere("impact_point", target, 0.002 * scene.size, COLOURS["impact"])
    return [
        (
            "ball",
            f"diameter {2 * r * 100:.1f} cm, x = {par['x_m'] * 100:.2f} cm, h = {par['h_m'] * 100:.2f} cm; "
            f"impact point (black) at t = {impact['tau'] * motion.duration:.3f} s",
        )
    ]


def _replay(scene: Scene3D, folders: list[Path | None], origin=None) -> list[tuple[str, str]]:
    """The physics replay's robot beside the plan, from the first simulation.json in `folders` that
    carries its trajectory (`origin`: the world pose (x, y, yaw) of the replay's world, for a walk)."""
    for folder in folders:
        path = Path(folder) / "simulation.json" if folder is not None else None
        if path is None or not path.exists():
            continue
        traj = read_document(path, "simulation").get("trajectory")
        if not traj:
            continue
        base = np.asarray(traj["base_pose"], float)
        if origin is not None and np.any(origin):  # replay world → scene world
            import pinocchio as pin

            from safemotion.report.viewer3d import planar

            o = planar(origin)
            out = []
            for row in base:
                m = o * pin.SE3(pin.Quaternion(row[3], row[4], row[5], row[6]).matrix(), row[:3])
                qn = pin.Quaternion(m.rotation)
                out.append(np.r_[m.translation, qn.w, qn.x, qn.y, qn.z])
            base = np.asarray(out)
        scene.simulated(np.asarray(traj["t"], float), base, np.asarray(traj["q"], float))
        return [("replay", "orange robot: the MuJoCo replay (simulate) beside the plan (grey)")]
    return []


def motion_scene(
    robot: Robot, motion: Motion, replays: list[Path | None] = ()
) -> tuple[Scene3D, list[tuple[str, str]]]:
    scene = Scene3D(robot)
    pieces = [Placed(motion, np.zeros(3), 0.0)]
    marker = draw_pieces(scene, robot, pieces)
    notes = _kick_decor(scene, motion) + _replay(scene, list(replays))
    scene.animate(pieces, marker)
    k = scene.size
    scene.floor([0.0, 0.0], [0.8 * k, 0.8 * k])
    scene.camera([0.02 * k, 0.0, 0.18 * k], [0.5 * k, 0.8 * k, 0.6 * k])
    return scene, notes


def walk_pieces(walk: dict) -> list[Placed]:
    pieces, t0 = [], 0.0
    for entry in walk["steps"]:
        for part in ("swing", "transfer"):
            m = Motion.from_dict(entry[part]["motion"])
            pieces.append(Placed(m, np.asarray(entry["support_pose"], float), t0))
            t0 += m.duration
    return pieces


def animate_walk(scene: Scene3D, pieces: list[Placed], marker=None) -> None:
    """A walk's clip (at most WALK_FRAMES frames), the floor under its pieces and the camera over them."""
    end = max(p.t0 + p.motion.duration for p in pieces)
    scene.animate(pieces, marker, rate_hz=min(50.0, WALK_FRAMES / end))
    xy = np.vstack([p.pose[:2] for p in pieces])
    centre, k = (xy.min(axis=0) + xy.max(axis=0)) / 2, scene.size
    span = max(0.9 * k, float(np.ptp(xy, axis=0).max()))
    scene.floor(centre, np.ptp(xy, axis=0) + 0.6 * k)
    eye = [centre[0] + 0.2 * span, centre[1] - 0.9 * span, 1.1 * span]
    scene.camera([centre[0], centre[1], 0.1 * k], eye)


def walk_scene(
    robot: Robot, walk: dict, replays: list[Path | None] = ()
) -> tuple[Scene3D, list[tuple[str, str]]]:
    from safemotion.navigate.collision import corners, inflate

    scene = Scene3D(robot)
    pieces = [Placed(p.motion.for_robot(robot), p.pose, p.t0) for p in walk_pieces(walk)]
    replay = _replay(scene, list(replays), pieces[0].pose)
    marker = draw_pieces(scene, robot, pieces, polygons=False)
    obstacles = np.asarray(walk.get("obstacles") or np.zeros((0, 5)), float).reshape(-1, 5)
    for k, rect in enumerate(obstacles):
        scene.box(
            f"obstacle{k}",
            [rect[0], rect[1], 0.005],
            [2 * rect[3], 2 * rect[4], 0.01],
            rect[2],
            COLOURS["obstacle"],
        )
        grown = inflate(rect[None], float(walk.get("margin_m", 0.0)))[0]
        scene.outline(f"margin{k}", corners(grown), COLOURS["margin"])
    goal, tol = walk["footsteps"].get("goal"), walk["footsteps"].get("tolerance_m")
    if goal is not None:
        a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        scene.outline("goal", np.c_[goal[0] + tol * np.cos(a), goal[1] + tol * np.sin(a)], COLOURS["goal"])
    animate_walk(scene, pieces, marker)
    notes = (
        [
            (
                "obstacles",
                f"{len(obstacles)} floor rectangles the feet avoid (grey, drawn 1 cm tall; dashed: "
                f"grown by the {walk.get('margin_m', 0.0)} m safety margin)",
            )
        ]
        if len(obstacles)
        else []
    )
    return scene, notes + replay


LEGEND = (
    "green: support polygon (the support sole; in double support the hull of both soles; not drawn for "
    "a walk); red line: the planned ZMP, red dot: the ZMP now; blue: the swing sole's path; outlines: each "
    "sole where a swing starts and lands (red right, blue left)"
)


def simulation_section(folders: list[Path]) -> tuple[str, str] | None:
    """The replay `simulate` wrote into the first of `folders` that has a simulation.json."""
    found = [Path(f) for f in folders if f is not None and (Path(f) / "simulation.json").exists()]
    if not found:
        return None
    folder = found[0]
    path = folder / "simulation.json"
    sim = read_document(path, "simulation")
    keys = (
        "fell",
        "support_slip_loaded_max_mm",
        "support_yaw_max_deg",
        "support_tilt_max_deg",
        "landing_error_mm",
        "loaded_slip_max_mm",
        "tracking_error_max_deg",
        "cop_vs_zmp_rms_mm",
        "torque_ratio_max",
        "impact_error_mm",
        "duration_s",
        "hold_s",
    )
    rows = [
        (k, f"{sim[k]:.4g}" if isinstance(sim[k], float) else str(sim[k]))
        for k in keys
        if sim.get(k) is not None
    ]
    content = facts(rows)
    if (folder / "simulation.png").exists():
        content += image(
            folder / "simulation.png",
            "MuJoCo replay: simulated against planned (CoP vs ZMP, slip, tracking, torque demand)",
        )
    return "Physics replay (MuJoCo) against the plan", content


def write_motion_html(
    robot: Robot,
    motion: Motion,
    certificate: Certificate | None,
    out: Path,
    plots: list[tuple[Path, str]],
    summary: list[str],
    solver: dict | None = None,
    source: Path | None = None,
) -> Path:
    """`out`/report.html of one motion; the replay is read from `out` or the motion file's folder `source`."""
    out = Path(out)
    scene, notes = motion_scene(robot, motion, [out, source])
    title = f"{(motion.task or {}).get('name', 'motion')} — {robot.name}"
    speed = playback_speed(motion.duration)
    sections = [
        (
            "Summary",
            f"<pre>{chr(10).join(summary)}</pre>"
            + facts(
                [("3D view", f"T = {motion.duration:.4f} s shown at {speed} × real time; {LEGEND}")] + notes
            ),
        )
    ]
    sections.append(("Plots", "".join(image(p, c) for p, c in plots if Path(p).exists())))
    if certificate is not None:
        sections.append(("Certificate", certificate_table(certificate)))
    sim = simulation_section([out, source])
    if sim:
        sections.append(sim)
    if solver:
        sections.append(("Solver record", record("IPOPT rounds, grid, timings (JSON)", solver)))
    sections.append(("Task", record("the task as planned (JSON)", motion.task)))
    return write_page(out / "report.html", title, scene.page(title, speed), sections)


def _walk_certificates(walk: dict, standings: list) -> str:
    """One row per motion of the walk: its library file, and whether it is certified — the library file is
    the one the walk recorded (SHA-256) and its bound certificate holds for the motion the walk embeds
    (`navigate.walk.walk_standing`)."""
    rows = [
        '<table id="walk-certificates" class="facts"><tr><th>#</th><th>step</th><th>motion</th>'
        "<th>library file</th><th>certificate</th><th>worst margin (%)</th></tr>"
    ]
    folder = Path(walk.get("library") or "")
    parts = [(i, entry, part) for i, entry in enumerate(walk["steps"], 1) for part in ("swing", "transfer")]
    for (i, entry, part), (_, _, standing) in zip(parts, standings):
        ref = entry[part]
        margin = ""
        if standing.certified:
            c = Certificate.from_dict(read_document(folder / ref["library_file"], "motion")["certificate"])
            margin = f"{c.margins().min():.3f}"
        label = "certified" if standing.certified else f"{standing.status}: {standing.reason}"
        rows.append(
            f"<tr><td>{i}</td><td>{entry['step']}</td><td>{part}</td><td>{ref['library_file']}</td>"
            f"<td>{label}</td><td>{margin}</td></tr>"
        )
    return "".join(rows) + "</table>"


def write_walk_html(
    robot: Robot, walk: dict, out: Path, plots: list[tuple[Path, str]], summary: list[str], standings: list
) -> Path:
    out = Path(out)
    scene, notes = walk_scene(robot, walk, [out])
    fs = walk["footsteps"]
    title = f"walk of {len(walk['steps'])} steps — {robot.name}"
    speed = 1.0 if scene.duration > 8 else 0.5
    rows = [
        ("3D view", f"{scene.duration:.2f} s of walking shown at {speed} × real time; {LEGEND}"),
        *notes,
        ("plan", f"{fs.get('method')}, {fs.get('expansions')} nodes expanded, cost {fs.get('cost', 0):.4f}"),
    ]
    table = [
        '<table class="facts"><tr><th>#</th><th>step</th><th>support</th><th>landing x, y (m), yaw (°)</th>'
        "<th>t (s)</th></tr>"
    ]
    for i, st in enumerate(fs["steps"], 1):
        x, y, yaw = st["landing_pose"]
        table.append(
            f"<tr><td>{i}</td><td>{st['step']}</td><td>{st['support']}</td><td>{x:.4f}, {y:.4f}, "
            f"{math.degrees(yaw):.1f}</td><td>{st['t_start']:.3f}–{st['t_end']:.3f}</td></tr>"
        )
    sections = [
        ("Summary", f"<pre>{chr(10).join(summary)}</pre>" + facts(rows)),
        ("Footsteps", "".join(table) + "</table>"),
        ("Certificates", _walk_certificates(walk, standings)),
        ("Plots", "".join(image(p, c) for p, c in plots if Path(p).exists())),
    ]
    sim = simulation_section([out])
    if sim:
        sections.append(sim)
    return write_page(out / "report.html", title, scene.page(title, speed), sections)
