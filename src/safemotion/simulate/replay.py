"""Physics replay of a motion in MuJoCo: does the robot stay up when it really executes the plan?

The robot starts in the motion's first posture with its support sole flat on the floor at the origin
(world = the support sole frame at t = 0). Each leg joint gets torque = feed-forward (the planner's
single-support inverse dynamics on the planned q, q̇, q̈) + PD on the planned q, q̇, **clipped to ±tau_max**;
after T the final posture is held (static feed-forward) for `hold_s`. Everything the planner assumed
(the support foot fixed, no slip, no yaw) is measured instead: the support sole's tilt, slip and yaw,
the slip of each sole while it carries ≥ LOADED_SHARE of the weight (and its drift at any load), each
swing's landing against its plan,
the measured centre of pressure against the planned ZMP, tracking errors, the torque demanded against
the limits, and for a kick the contact point at the impact time against its target.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput
from safemotion.model.evaluate import Evaluator, motion_evaluator
from safemotion.robot.load import Robot
from safemotion.robot.workspace import Workspace
from safemotion.simulate.mjcf import PhysicsOptions, mjcf
from safemotion.trajectory.motion import Motion
from safemotion.trajectory.spline import SplineMotion

FALL_DROP_M = 0.03  # base lower than this below its start: fallen
FALL_TILT_DEG = 20.0  # base tilted more than this: fallen
LIFTED_M = 0.001  # swing sole origin this high: lifted off (touch-down is the next contact after it)
# a sole carrying less than this share of the weight is not supporting the robot (the departing foot at the
# end of a transfer: the next swing foot, resting on the floor): its drift is reported apart from the slip
LOADED_SHARE = 0.05
MAX_HOLD_S = 60.0  # the final posture is held at most this long
MAX_STEPS = 1_000_000  # physics steps of one replay (motions + hold): measured ≈ 0.09 ms a step, ≈ 90 s
TRAJECTORY_HZ = 100.0  # samples per second of the simulated motion written with the replay


@dataclass(frozen=True)
class Controller:
    """Joint PD around the plan plus feed-forward: Γ = clip(Γ_ff + kp (q_ref − q) + kd (q̇_ref − q̇), ±tau_max)
    (kp N·m/rad, kd N·m·s/rad; the same for every joint)."""

    kp: float = 100.0
    kd: float = 2.0
    clip: bool = True
    feed_forward: bool = True

    def to_dict(self) -> dict:
        return {**asdict(self), "law": "feed-forward inverse dynamics + joint PD, clipped at ±tau_max"}


@dataclass
class Simulation:
    """What the replay measured (SI units unless the name says otherwise) and its time series."""

    fell: bool
    support_tilt_max_deg: float
    support_slip_max_mm: float
    support_yaw_max_deg: float
    cop_vs_zmp_rms_mm: float
    tracking_error_max_deg: float
    torque_ratio_max: float  # demanded (before clipping) / limit, worst joint and instant
    saturated_fraction: float  # of control steps with some joint clipped
    base_drop_max_mm: float
    base_tilt_max_deg: float
    swing_touchdown_s: float | None  # first instant after lift-off at which the swing sole touches the floor
    touchdown_early_ms: float | None  # planned touch-down (T) minus the simulated one
    touchdown_force_max_n: float | None  # peak normal force on the swing sole within 50 ms of touch-down
    swing_floor_force_mid_max_n: float  # peak normal force of the floor on the swing sole in [T/3, 2T/3]
    impact_error_mm: float | None
    impact_speed_m_s: float | None
    landing_error_mm: float  # swing sole origin at the end of the first motion vs where it was planned
    landing_yaw_error_deg: float
    placed_slip_max_mm: float  # the swing sole, after the first motion: drift from where it landed
    placed_yaw_max_deg: float
    support_slip_loaded_max_mm: float  # support sole's slip while it carries ≥ LOADED_SHARE of the weight
    placed_slip_loaded_max_mm: float  # the landed sole's slip while loaded, from where it took the load
    loaded_slip_max_mm: float  # either sole, within any stretch it carries ≥ LOADED_SHARE, from that stretch's start
    loaded_yaw_max_deg: float
    landings: list  # per single-support motion: {"motion", "foot", "error_mm", "yaw_error_deg"} at its end
    duration_s: float
    hold_s: float
    controller: dict
    model: dict
    seconds: float
    series: dict = field(repr=False, default_factory=dict)

    def to_dict(self) -> dict:
        """Every measured number, and the simulated motion itself (≤ TRAJECTORY_HZ samples per second) to
        draw beside the plan."""
        out = {k: v for k, v in asdict(self).items() if k != "series"}
        s = self.series
        if len(s.get("t", ())) and len(s.get("q", ())):
            step = max(1, int(round(1.0 / (TRAJECTORY_HZ * max(float(np.median(np.diff(s["t"]))), 1e-9)))))
            keep = np.r_[np.arange(0, len(s["t"]), step), len(s["t"]) - 1] if len(s["t"]) > 1 else np.zeros(1, int)
            keep = np.unique(keep)
            out["trajectory"] = {"t": s["t"][keep].tolist(), "base_pose": np.round(s["base_pose"][keep], 7).tolist(),
                                 "q": np.round(s["q"][keep], 7).tolist(),
                                 "frame": "world = the first motion's support sole frame at t = 0; base_pose = "
                                          "(x, y, z, qw, qx, qy, qz) of the free base; q in the leg_joints order"}
        return out


def _planar(position: np.ndarray, rotation_row_major: np.ndarray) -> np.ndarray:
    """(x, y, yaw) of a frame lying flat on the floor, from its position and row-major rotation."""
    r = np.asarray(rotation_row_major).reshape(3, 3)
    return np.array([position[0], position[1], math.atan2(r[1, 0], r[0, 0])])


def _to_world(piece: dict, placement: np.ndarray) -> dict:
    """A motion's planned ZMP and swing sole pose, from its support sole frame to the replay's world
    (the first motion's support sole frame at t = 0) through that sole's planned `placement` (x, y, yaw)."""
    if not np.any(placement):
        return piece
    c, s = math.cos(placement[2]), math.sin(placement[2])
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rot = piece["swing_rotation"].reshape(-1, 3, 3)
    return {**piece, "zmp": piece["zmp"] @ rz[:2, :2].T + placement[:2],
            "swing_position": piece["swing_position"] @ rz.T + np.r_[placement[:2], 0.0],
            "swing_rotation": (rz @ rot).reshape(-1, 9)}


def loaded_slip_series(xy: np.ndarray, loaded: np.ndarray) -> np.ndarray:
    """(n,) displacement (m) of a sole from where its current loaded stretch began; NaN while unloaded."""
    out = np.full(len(xy), np.nan)
    edges = np.flatnonzero(np.diff(np.r_[0, loaded.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        out[a:b] = np.linalg.norm(xy[a:b] - xy[a], axis=1)
    return out


def _episodes_slip(xy: np.ndarray, yaw: np.ndarray, loaded: np.ndarray) -> tuple[float, float]:
    """Largest displacement (m) and turn (deg) of a sole, within each stretch of instants it is loaded,
    from where it was when that stretch began: how far it slid while it supported the robot."""
    slip = turn = 0.0
    edges = np.flatnonzero(np.diff(np.r_[0, loaded.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        slip = max(slip, float(np.max(np.linalg.norm(xy[a:b] - xy[a], axis=1))))
        turn = max(turn, float(np.max(np.abs(np.degrees(np.angle(np.exp(1j * (yaw[a:b] - yaw[a]))))))))
    return slip, turn


def _base_placement(robot: Robot, motion: Motion, q0: np.ndarray) -> pin.SE3:
    """The free base's placement that puts the support sole frame at the world origin, axes aligned."""
    model = robot.pin_model
    data = model.createData()
    q = pin.neutral(model)
    for name, value in zip(robot.leg_joints, q0):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(robot.sole_frame(motion.support))].inverse()


class Replay:
    """A MuJoCo model of `robot` (built once) that replays motions; the evaluators of the planned motions
    are kept in `workspace` (default: the replay's own)."""

    def __init__(self, robot: Robot, options: PhysicsOptions = PhysicsOptions(),
                 workspace: Workspace | None = None):
        self.robot, self.options = robot, options
        self.workspace = Workspace.of(robot, workspace)
        self.model = mujoco.MjModel.from_xml_string(mjcf(robot, options))
        m = self.model
        self.qpos = np.array([m.joint(j).qposadr[0] for j in robot.leg_joints])
        self.qvel = np.array([m.joint(j).dofadr[0] for j in robot.leg_joints])
        self.actuators = np.array([m.actuator(j).id for j in robot.leg_joints])
        self.tau_max = robot.limit_array("tau_max")
        self.base_body = m.body(robot.pin_model.names[1]).id
        self.sole_site = {f: m.site(f"{f}_sole").id for f in ("right", "left")}
        self.sole_geom = {f: m.geom(f"{f}_sole").id for f in ("right", "left")}
        self.floor = m.geom("floor").id

    def evaluator(self, support: str, task: dict | None = None, n_coefficients: int = 5) -> Evaluator:
        """The planner's model of a motion: single support on `support`, or the double support of `task`."""
        return motion_evaluator(self.robot, support, task, n_coefficients, self.workspace)

    def _plan(self, motion, times: np.ndarray) -> dict[str, np.ndarray]:
        """q, dq, planned feed-forward torques, ZMP and swing sole pose of one motion at `times` (s)."""
        if isinstance(motion, SplineMotion):  # any planner's splines: the state from them, then the model
            ev = self.evaluator(motion.support)
            state = [motion.evaluate(times, d) for d in range(3)]
            return {**ev.pointwise(*state), "q": state[0], "dq": state[1]}
        task = motion.task or {}
        return self.evaluator(motion.support, task, motion.trajectory.coefficients.shape[1]).at_times(motion, times)

    def start(self, motion: Motion, q0: np.ndarray) -> mujoco.MjData:
        data = mujoco.MjData(self.model)
        base = _base_placement(self.robot, motion, q0)
        q = pin.Quaternion(base.rotation)
        data.qpos[:7] = np.r_[base.translation, q.w, q.x, q.y, q.z]
        data.qpos[self.qpos] = q0
        mujoco.mj_forward(self.model, data)
        return data

    def _sole_wrench(self, data: mujoco.MjData, foot: str) -> tuple[float, np.ndarray]:
        """(normal force N, centre of pressure (x, y) m, world) of the floor on `foot`'s sole box."""
        geom, force = self.sole_geom[foot], np.zeros(6)
        fz, moment = 0.0, np.zeros(2)
        for i in range(data.ncon):
            c = data.contact[i]
            if geom not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(self.model, data, i, force)
            f_world = c.frame.reshape(3, 3).T @ force[:3]  # contact frame → world
            f_up = abs(f_world[2])
            fz += f_up
            moment += f_up * c.pos[:2]
        return fz, (moment / fz if fz > 1e-9 else np.full(2, np.nan))

    def _combined_cop(self, data: mujoco.MjData) -> np.ndarray:
        """Centre of pressure (x, y) m, world, of the floor on both soles together."""
        (fa, ca_), (fb, cb) = (self._sole_wrench(data, f) for f in ("right", "left"))
        total = fa + fb
        if total <= 1e-9:
            return np.full(2, np.nan)
        return (fa * np.nan_to_num(ca_) + fb * np.nan_to_num(cb)) / total

    def run(self, motion, controller: Controller = Controller(), hold_s: float = 1.0,
            record_every: int = 10) -> Simulation:
        """Replay `motion` — or a list of motions back to back (a step: its swing, then its transfer; a walk:
        its steps), each starting in the joint posture the previous one ends in, a motion on the other foot
        standing where the previous one planned that sole — then hold the last posture for `hold_s` seconds
        (static feed-forward: the plan's torques at rest at its end). World: the first motion's support
        sole frame at t = 0."""
        start = time.perf_counter()
        robot, m, dt = self.robot, self.model, self.options.timestep_s
        motions = [x.for_robot(robot) for x in (motion if isinstance(motion, (list, tuple)) else [motion])]
        if not motions:
            raise InvalidInput("nothing to replay: no motion given")
        if not (math.isfinite(hold_s) and 0 <= hold_s <= MAX_HOLD_S):
            raise InvalidInput(f"hold_s must be a number of seconds in [0, {MAX_HOLD_S:g}], got {hold_s!r}")
        n_steps = (sum(mo.duration for mo in motions) + hold_s) / dt
        if not n_steps <= MAX_STEPS:
            raise InvalidInput(f"the replay would take {n_steps:.3g} physics steps of {dt * 1000:g} ms; at most "
                               f"{MAX_STEPS} (a larger timestep or a shorter hold)")
        motion = motions[0]
        pieces, offset, placements = [], 0.0, [np.zeros(3)]
        for i, mo in enumerate(motions):
            n_i = int(math.floor(mo.duration / dt + 1e-9)) + 1
            t_i = np.minimum(np.arange(n_i) * dt, mo.duration)
            piece = self._plan(mo, t_i)
            if i:
                gap = np.abs(piece["q"][0] - pieces[-1]["q"][-1]).max()
                if gap > 1e-6:
                    raise InvalidInput(f"motion {i + 1} does not start where motion {i} ends ({gap:.2e} rad apart)")
                if mo.support == motions[i - 1].support:
                    placements.append(placements[-1])
                else:  # it stands on the other sole of the previous motion, where that one planned it (world)
                    placements.append(_planar(pieces[-1]["swing_position"][-1], pieces[-1]["swing_rotation"][-1]))
                piece = {k: v[1:] for k, v in piece.items()}
            pieces.append(_to_world(piece, placements[-1]))
            offset += mo.duration
        keys = ("q", "dq", "tau", "zmp", "swing_position", "swing_rotation")
        plan = {k: np.concatenate([p[k] for p in pieces]) for k in keys}
        T, T0 = offset, motion.duration
        n_motion = len(plan["q"])
        n_first = len(pieces[0]["q"])
        ends = np.cumsum([len(p["q"]) for p in pieces]) - 1  # sample index of each motion's end
        single = [((mo.task or {}).get("phase", "single") == "single") for mo in motions]
        n_total = n_motion + int(round(hold_s / dt))
        q_end = plan["q"][-1]
        static = plan["tau"][-1]  # at rest at the end: the static feed-forward of the final load
        data = self.start(motion, plan["q"][0])
        base0, sole0 = data.xpos[self.base_body].copy(), data.site_xpos[self.sole_site[motion.support]].copy()
        self._base_axis0 = data.xmat[self.base_body].reshape(3, 3)[:, 2].copy()
        swing = "left" if motion.support == "right" else "right"
        impact = motion.task.get("impact") if motion.task else None
        k_impact = int(round(impact["tau"] * T / dt)) if impact else -1

        rec = {k: [] for k in ("t", "q_err", "ratio", "tilt", "slip", "yaw", "cop", "zmp", "base_drop",
                               "base_tilt", "swing_fz", "support_fz", "placed_slip", "xy_right", "xy_left", "yaw_right", "yaw_left",
                               "fz_right", "fz_left", "base_pose", "q")}
        landings = []  # per single-support motion: its swing sole at its end against the plan
        saturated, touchdown, lifted = 0, None, False
        impact_point = impact_velocity = None
        landed = None  # (position, yaw) of the swing sole at the end of the first motion
        placed_slip = placed_yaw = 0.0
        for k in range(n_total):
            if k < n_motion:
                q_ref, dq_ref, ff = plan["q"][k], plan["dq"][k], plan["tau"][k]
            else:
                q_ref, dq_ref, ff = q_end, 0.0, static
            q, dq = data.qpos[self.qpos], data.qvel[self.qvel]
            tau = (ff if controller.feed_forward else 0.0) + controller.kp * (q_ref - q) + controller.kd * (dq_ref - dq)
            ratio = np.abs(tau) / self.tau_max
            if controller.clip:
                saturated += bool(np.any(ratio > 1))
                tau = np.clip(tau, -self.tau_max, self.tau_max)
            data.ctrl[self.actuators] = tau
            if k == k_impact:
                impact_point, impact_velocity = self._point_state(data, swing, impact)
            if k == n_first - 1:
                landed = self._sole_pose(data, swing)
            if k in ends:
                i = int(np.searchsorted(ends, k))
                if single[i]:
                    foot = "left" if motions[i].support == "right" else "right"
                    pos, yaw = self._sole_pose(data, foot)
                    want = _planar(plan["swing_position"][k], plan["swing_rotation"][k])
                    landings.append({"motion": i, "foot": foot, "error_mm": float(np.linalg.norm(pos[:2] - want[:2]) * 1e3),
                                     "yaw_error_deg": abs(math.degrees(math.remainder(yaw - want[2], 2 * math.pi)))})
            drift = math.nan
            if landed is not None:
                pos, yaw = self._sole_pose(data, swing)
                drift = float(np.linalg.norm(pos[:2] - landed[0][:2]))
                placed_slip = max(placed_slip, drift)
                placed_yaw = max(placed_yaw, abs(math.degrees(yaw - landed[1])))
            if k % record_every == 0 or k == n_total - 1:
                self._record(rec, data, k * dt, q_ref, q, ratio, motion.support, sole0, base0, plan, k, n_motion)
                rec["placed_slip"].append(drift)
                for foot in ("right", "left"):
                    pos, yaw = self._sole_pose(data, foot)
                    rec[f"xy_{foot}"].append(pos[:2])
                    rec[f"yaw_{foot}"].append(yaw)
                    rec[f"fz_{foot}"].append(rec["support_fz" if foot == motion.support else "swing_fz"][-1])
                fz_swing = rec["swing_fz"][-1]
                if data.site_xpos[self.sole_site[swing]][2] > LIFTED_M:
                    lifted = True
                elif lifted and touchdown is None and fz_swing > 0:
                    touchdown = k * dt
            mujoco.mj_step(m, data)
        s = {k: np.array(v) for k, v in rec.items()}
        weight = float(np.sum(m.body_mass)) * float(np.linalg.norm(m.opt.gravity))
        episodes = {f: _episodes_slip(s[f"xy_{f}"], s[f"yaw_{f}"], s[f"fz_{f}"] >= LOADED_SHARE * weight)
                    for f in ("right", "left")}
        slip_loaded, placed_loaded_max = episodes[motion.support][0] * 1e3, episodes[swing][0] * 1e3
        in_motion = s["t"] <= T
        cop_err = np.linalg.norm(s["cop"][in_motion] - s["zmp"][in_motion], axis=1)
        cop_err = cop_err[np.isfinite(cop_err)]
        fell = bool(np.max(s["base_drop"]) > FALL_DROP_M or np.max(s["base_tilt"]) > FALL_TILT_DEG)
        middle = (s["t"] >= T0 / 3) & (s["t"] <= 2 * T0 / 3)
        mid_force = float(np.max(s["swing_fz"][middle])) if np.any(middle) else 0.0
        early = force = None
        if touchdown is not None:
            early = (T0 - touchdown) * 1e3
            near = (s["t"] >= touchdown) & (s["t"] <= touchdown + 0.05)
            force = float(np.max(s["swing_fz"][near]))
        impact_error = impact_speed = None
        if impact_point is not None:
            target = np.asarray(impact["target_support_sole_m"])  # support sole frame at t = 0 = world
            impact_error = float(np.linalg.norm(impact_point - target) * 1e3)
            impact_speed = float(impact_velocity[0])
        planned = plan["swing_position"][n_first - 1]
        r_plan = plan["swing_rotation"][n_first - 1].reshape(3, 3)
        landing = float(np.linalg.norm(landed[0] - planned) * 1e3)
        landing_yaw = abs(math.degrees(landed[1] - math.atan2(r_plan[1, 0], r_plan[0, 0])))
        return Simulation(
            fell=fell, support_tilt_max_deg=float(np.max(s["tilt"])),
            support_slip_max_mm=float(np.max(s["slip"]) * 1e3),
            support_yaw_max_deg=float(np.max(np.abs(s["yaw"]))),
            cop_vs_zmp_rms_mm=float(np.sqrt(np.mean(cop_err**2)) * 1e3) if cop_err.size else math.nan,
            tracking_error_max_deg=float(np.degrees(np.max(np.abs(s["q_err"])))),
            torque_ratio_max=float(np.max(s["ratio"])), saturated_fraction=saturated / n_total,
            base_drop_max_mm=float(np.max(s["base_drop"]) * 1e3), base_tilt_max_deg=float(np.max(s["base_tilt"])),
            swing_touchdown_s=touchdown, touchdown_early_ms=early, touchdown_force_max_n=force,
            swing_floor_force_mid_max_n=mid_force,
            impact_error_mm=impact_error, impact_speed_m_s=impact_speed,
            landing_error_mm=landing, landing_yaw_error_deg=landing_yaw, placed_slip_max_mm=placed_slip * 1e3,
            placed_yaw_max_deg=placed_yaw, support_slip_loaded_max_mm=slip_loaded,
            placed_slip_loaded_max_mm=placed_loaded_max,
            loaded_slip_max_mm=max(v[0] for v in episodes.values()) * 1e3,
            loaded_yaw_max_deg=max(v[1] for v in episodes.values()), landings=landings, duration_s=T, hold_s=hold_s, controller=controller.to_dict(),
            model={"engine": f"MuJoCo {mujoco.__version__}", **self.options.to_dict(),
                   "friction": self.options.mu_scale * self.robot.mu, "mass_kg": float(np.sum(m.body_mass)),
                   "free_base": True, "collision": "one box per sole, floor plane"},
            seconds=time.perf_counter() - start, series=s)

    def _sole_pose(self, data, foot: str) -> tuple[np.ndarray, float]:
        """World position (m) and yaw (rad) of `foot`'s sole frame now."""
        site = self.sole_site[foot]
        r = data.site_xmat[site].reshape(3, 3)
        return data.site_xpos[site].copy(), math.atan2(r[1, 0], r[0, 0])

    def _point_state(self, data, swing: str, impact: dict) -> tuple[np.ndarray, np.ndarray]:
        """World position and velocity of the impact contact point (swing sole frame) now."""
        site = self.sole_site[swing]
        r = data.site_xmat[site].reshape(3, 3)
        p = data.site_xpos[site] + r @ np.asarray(impact["contact_point_swing_sole_m"])
        vel = np.zeros(6)
        body = self.model.site_bodyid[site]
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY, body, vel, 0)
        com = data.xipos[body]  # mj_objectVelocity is taken at the body's centre of mass, world axes
        v = vel[3:] + np.cross(vel[:3], p - com)
        return p, v

    def _record(self, rec, data, t, q_ref, q, ratio, support, sole0, base0, plan, k, n_motion):
        site = self.sole_site[support]
        r = data.site_xmat[site].reshape(3, 3)
        rec["t"].append(t)
        rec["q_err"].append(q - q_ref)
        rec["ratio"].append(ratio.max())
        rec["tilt"].append(math.degrees(math.acos(min(1.0, abs(r[2, 2])))))
        rec["slip"].append(float(np.linalg.norm(data.site_xpos[site][:2] - sole0[:2])))
        rec["yaw"].append(math.degrees(math.atan2(r[1, 0], r[0, 0])))
        rec["cop"].append(self._combined_cop(data))
        rec["zmp"].append(plan["zmp"][k] if k < n_motion else np.full(2, np.nan))
        base = data.xpos[self.base_body]
        rec["base_drop"].append(float(base0[2] - base[2]))
        axis = data.xmat[self.base_body].reshape(3, 3)[:, 2]
        rec["base_tilt"].append(math.degrees(math.acos(min(1.0, float(axis @ self._base_axis0)))))
        rec["swing_fz"].append(self._sole_wrench(data, "left" if support == "right" else "right")[0])
        rec["support_fz"].append(self._sole_wrench(data, support)[0])
        rec["base_pose"].append(data.qpos[:7].copy())  # x, y, z, qw, qx, qy, qz (MuJoCo), world
        rec["q"].append(q.copy())


def simulate(robot: Robot, motion: Motion, controller: Controller = Controller(),
             options: PhysicsOptions = PhysicsOptions(), hold_s: float = 1.0) -> Simulation:
    """Replay `motion` on `robot` in MuJoCo (see module); build a `Replay` to reuse the model."""
    return Replay(robot, options).run(motion, controller, hold_s)
