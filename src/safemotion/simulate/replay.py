"""Physics replay of a motion in MuJoCo: does the robot stay up when it really executes the plan?

The robot starts in the motion's first posture with its support sole flat on the floor at the origin
(world = the support sole frame at t = 0). Each leg joint gets torque = feed-forward (the planner's
single-support inverse dynamics on the planned q, q̇, q̈) + PD on the planned q, q̇ (HOAP-3's gains scaled to
the robot unless given: `scaled_gains`), **clipped to ±tau_max**;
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
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, replace

import mujoco
import numpy as np
import pinocchio as pin

from safemotion.errors import InvalidInput
from safemotion.model.evaluate import Evaluator, motion_evaluator, motion_values
from safemotion.robot.load import Robot
from safemotion.robot.proportions import proportions
from safemotion.robot.workspace import Workspace
from safemotion.simulate.mjcf import PhysicsOptions, mjcf
from safemotion.trajectory.motion import Motion
from safemotion.trajectory.spline import SplineMotion

FALL_DROP_M = 0.03  # base lower than this below its start: fallen (HOAP-3; × the robot's leg ratio)
FALL_TILT_DEG = 20.0  # base tilted more than this: fallen
LIFTED_M = 0.001  # swing sole origin this high: lifted off (touch-down is the next contact after it)
# a sole carrying less than this share of the weight is not supporting the robot (the departing foot at the
# end of a transfer: the next swing foot, resting on the floor): its drift is reported apart from the slip
LOADED_SHARE = 0.05
MAX_HOLD_S = 60.0  # the final posture is held at most this long
MAX_STEPS = 1_000_000  # physics steps of one replay (motions + hold): measured ≈ 0.09 ms a step, ≈ 90 s
TRAJECTORY_HZ = 100.0  # samples per second of the simulated motion written with the replay


# The gains the replay was tuned with on HOAP-3 (benchmarks/bench_contact.py: its verdicts do not change
# from kp 50 to 200, kd 1 to 3), and what they scale with on another robot (`scaled_gains`).
HOAP3_KP = 100.0  # N·m/rad
HOAP3_KD = 2.0  # N·m·s/rad
HOAP3_MASS_KG = 8.8024  # robot/data/hoap3.urdf
GAIN_DIGITS = 6  # scale factors rounded: HOAP-3's are exactly 1.0 whatever the last bits of its model


def scaled_gains(robot: Robot) -> tuple[float, float]:
    """(kp N·m/rad, kd N·m·s/rad) for `robot`: HOAP-3's (HOAP3_KP, HOAP3_KD) scaled by similarity, exactly
    HOAP-3's for HOAP-3. m = mass, h = leg length (`robot/proportions.py`), ratios to HOAP-3's:
    - kp × m·h: the PD torque per radian in proportion to the gravity torques it corrects (m g h);
    - kd × m·h^1.5: the same damping ratio (kd / 2√(kp·I) with I ∝ m h²). No cap for the lightest link:
      MuJoCo integrates the −kd q̇ term implicitly (`Replay.run`), stable at any kd."""
    size = proportions(robot)
    mass = robot.mass / HOAP3_MASS_KG
    stiffness = round(mass * size.leg, GAIN_DIGITS)
    damping = round(mass * size.leg**1.5, GAIN_DIGITS)
    return round(HOAP3_KP * stiffness, GAIN_DIGITS), round(HOAP3_KD * damping, GAIN_DIGITS)


@dataclass(frozen=True)
class Controller:
    """Joint PD around the plan plus feed-forward: Γ = clip(Γ_ff + kp (q_ref − q) + kd (q̇_ref − q̇), ±tau_max)
    (kp N·m/rad, kd N·m·s/rad; the same for every joint). A gain left None is the robot's `scaled_gains`
    (HOAP-3: kp 100, kd 2); `for_robot` fills it in, and a replay records the gains it used."""

    kp: float | None = None
    kd: float | None = None
    clip: bool = True
    feed_forward: bool = True

    def for_robot(self, robot: Robot, workspace: Workspace | None = None) -> "Controller":
        """This controller with its gains left None set to `robot`'s `scaled_gains` (kept in `workspace`)."""
        if self.kp is not None and self.kd is not None:
            return self
        kp, kd = Workspace.of(robot, workspace).cached(("simulate.gains",), lambda: scaled_gains(robot))
        return replace(self, kp=kp if self.kp is None else self.kp, kd=kd if self.kd is None else self.kd)

    def to_dict(self) -> dict:
        return {
            **asdict(self),
            "law": "feed-forward inverse dynamics + joint PD, clipped at ±tau_max; the PD's q and q̇ terms "
            "are MuJoCo actuator biases (its implicitfast integrator takes −kd q̇ implicitly)",
        }


class TorqueLaw:
    """A `Controller`'s law for joints limited to `tau_max` (N·m), evaluated in preallocated arrays: one
    physics step per call, with the same floating-point operations as Γ_ff + kp (q_ref − q) + kd (q̇_ref − q̇)
    in that order, then the clip."""

    def __init__(self, controller: Controller, tau_max: np.ndarray):
        self.kp, self.kd, self.clip = controller.kp, controller.kd, controller.clip
        self.feed_forward = controller.feed_forward
        self.tau_max, self.low = np.asarray(tau_max, dtype=float), -np.asarray(tau_max, dtype=float)
        self.tau, self.damping, self.ratio = (np.empty(len(self.tau_max)) for _ in range(3))

    def __call__(
        self, q_ref: np.ndarray, dq_ref: np.ndarray | float, ff: np.ndarray, q: np.ndarray, dq: np.ndarray
    ) -> tuple[np.ndarray, float, bool]:
        """(Γ N·m — overwritten by the next call —, max over the joints of |Γ demanded| / tau_max, whether
        some joint was clipped), as `Controller.torque`."""
        tau, damping, ratio = self.tau, self.damping, self.ratio
        np.subtract(q_ref, q, out=tau)
        np.multiply(self.kp, tau, out=tau)
        np.add(ff if self.feed_forward else 0.0, tau, out=tau)
        np.subtract(dq_ref, dq, out=damping)
        np.multiply(self.kd, damping, out=damping)
        np.add(tau, damping, out=tau)
        np.divide(np.abs(tau, out=ratio), self.tau_max, out=ratio)
        worst = float(np.maximum.reduce(ratio))
        if not self.clip:
            return tau, worst, False
        # |Γ| > tau_max exactly when its ratio rounds above 1; a NaN ratio hides the others from max()
        clipped = worst > 1.0 if worst == worst else bool((ratio > 1.0).any())
        if clipped:
            np.clip(tau, self.low, self.tau_max, out=tau)
        return tau, worst, clipped

    def command(
        self, q_ref: np.ndarray, dq_ref: np.ndarray | float, ff: np.ndarray, out: np.ndarray
    ) -> np.ndarray:
        """The actuators' input Γ_ff + kp q_ref + kd q̇_ref (N·m) in `out`: with their bias −kp q − kd q̇
        (`Replay._servo`) the law's Γ before the clip."""
        np.multiply(self.kp, q_ref, out=out)
        if self.feed_forward:
            np.add(ff, out, out=out)
        return np.add(out, np.multiply(self.kd, dq_ref), out=out)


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
    loaded_slip_max_mm: (
        float  # either sole, within any stretch it carries ≥ LOADED_SHARE, from that stretch's start
    )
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
            keep = (
                np.r_[np.arange(0, len(s["t"]), step), len(s["t"]) - 1]
                if len(s["t"]) > 1
                else np.zeros(1, int)
            )
            keep = np.unique(keep)
            out["trajectory"] = {
                "t": s["t"][keep].tolist(),
                "base_pose": np.round(s["base_pose"][keep], 7).tolist(),
                "q": np.round(s["q"][keep], 7).tolist(),
                "frame": "world = the first motion's support sole frame at t = 0; base_pose = "
                "(x, y, z, qw, qx, qy, qz) of the free base; q in the leg_joints order",
            }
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
    return {
        **piece,
        "zmp": piece["zmp"] @ rz[:2, :2].T + placement[:2],
        "swing_position": piece["swing_position"] @ rz.T + np.r_[placement[:2], 0.0],
        "swing_rotation": (rz @ rot).reshape(-1, 9),
    }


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


@dataclass(frozen=True)
class Stitched:
    """Motions placed one after another on the physics time grid, in the replay's world (the first motion's
    support sole frame at t = 0): each starts in the joint posture the previous one ends in, a motion on the
    other foot standing where the previous one planned that sole. `plan` holds, per sample: q (rad), dq
    (rad/s), tau (planned feed-forward, N·m), zmp (m), swing_position (m), swing_rotation (row-major)."""

    motions: list
    plan: dict[str, np.ndarray]
    ends: np.ndarray  # sample index of each motion's end
    n_first: int  # samples of the first motion
    duration_s: float  # all the motions together

    @property
    def first(self) -> Motion:
        return self.motions[0]

    @property
    def n_samples(self) -> int:
        return len(self.plan["q"])

    def reference(self, k: int) -> tuple[np.ndarray, np.ndarray | float, np.ndarray]:
        """(q_ref rad, dq_ref rad/s, feed-forward N·m) at physics step `k`; after the motions the last posture
        at rest with the static feed-forward of the final load."""
        if k < self.n_samples:
            return self.plan["q"][k], self.plan["dq"][k], self.plan["tau"][k]
        return self.plan["q"][-1], 0.0, self.plan["tau"][-1]

    def references(self, n_steps: int) -> Iterator[tuple[np.ndarray, np.ndarray | float, np.ndarray]]:
        """`reference(k)` for k = 0 … n_steps − 1 (n_steps ≥ n_samples), one after another."""
        yield from zip(self.plan["q"], self.plan["dq"], self.plan["tau"])
        rest = self.reference(self.n_samples)
        for _ in range(n_steps - self.n_samples):
            yield rest


@dataclass(frozen=True)
class Push:
    """A push on the pelvis (the free base, at its origin): `impulse_ns` N·s spread evenly over `duration_s`
    from `at_s` s of the replay, horizontal, `direction_deg` from the world x axis (the first support sole's
    frame)."""

    at_s: float
    impulse_ns: float
    direction_deg: float = 0.0
    duration_s: float = 0.01

    def __post_init__(self):
        for name in ("at_s", "impulse_ns", "direction_deg", "duration_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidInput(f"push {name} must be a finite number, got {v!r}")
        if self.at_s < 0 or self.impulse_ns < 0 or self.duration_s <= 0:
            raise InvalidInput(f"a push needs at_s ≥ 0, impulse_ns ≥ 0 and duration_s > 0, got {self}")

    def force(self) -> np.ndarray:
        """The force (N, world) while it acts."""
        a = math.radians(self.direction_deg)
        return self.impulse_ns / self.duration_s * np.array([math.cos(a), math.sin(a), 0.0])


class Replay:
    """A MuJoCo model of `robot` (built once) that replays motions; the evaluators of the planned motions
    are kept in `workspace` (default: the replay's own)."""

    def __init__(
        self, robot: Robot, options: PhysicsOptions = PhysicsOptions(), workspace: Workspace | None = None
    ):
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
        return motion_values(self.robot, motion, times, self.workspace)

    def start(self, motion: Motion, q0: np.ndarray) -> mujoco.MjData:
        data = mujoco.MjData(self.model)
        base = _base_placement(self.robot, motion, q0)
        q = pin.Quaternion(base.rotation)
        data.qpos[:7] = np.r_[base.translation, q.w, q.x, q.y, q.z]
        data.qpos[self.qpos] = q0
        mujoco.mj_forward(self.model, data)
        return data

    def sole_forces(self, data: mujoco.MjData) -> dict[str, list[float]]:
        """Per foot, [Σ f_z (N), Σ f_z·x, Σ f_z·y (N·m)] over the floor's contacts on its sole box: the normal
        force and its moment arms at the contact points (world), summed in contact order."""
        out = {foot: [0.0, 0.0, 0.0] for foot in self.sole_geom}
        if not data.ncon:
            return out
        contact, force = data.contact, np.zeros(6)
        frames, points = contact.frame.tolist(), contact.pos.tolist()
        for i, pair in enumerate(zip(contact.geom1.tolist(), contact.geom2.tolist())):
            feet = [foot for foot, geom in self.sole_geom.items() if geom in pair]
            if not feet:
                continue
            mujoco.mj_contactForce(self.model, data, i, force)
            f, r = force.tolist(), frames[i]  # contact frame, rows = its axes in world
            f_up = abs(r[2] * f[0] + r[5] * f[1] + r[8] * f[2])  # world z of the force
            for foot in feet:
                acc = out[foot]
                acc[0] += f_up
                acc[1] += f_up * points[i][0]
                acc[2] += f_up * points[i][1]
        return out

    def sole_wrench(self, data: mujoco.MjData, foot: str) -> tuple[float, np.ndarray]:
        """(normal force N, centre of pressure (x, y) m, world) of the floor on `foot`'s sole box."""
        fz, mx, my = self.sole_forces(data)[foot]
        return fz, (np.array([mx / fz, my / fz]) if fz > 1e-9 else np.full(2, np.nan))

    def combined_cop(self, data: mujoco.MjData) -> np.ndarray:
        """Centre of pressure (x, y) m, world, of the floor on both soles together."""
        return np.array(_combined_cop(self.sole_forces(data)))

    def run(
        self,
        motion,
        controller: Controller = Controller(),
        hold_s: float = 1.0,
        record_every: int = 10,
        push: Push | None = None,
        placements: list | None = None,
    ) -> Simulation:
        """Replay `motion` — or a list of motions back to back (a step: its swing, then its transfer; a walk:
        its steps; see `Stitched`) — then hold the last posture for `hold_s` seconds (static feed-forward:
        the plan's torques at rest at its end), recording every `record_every` physics steps; the gains
        `controller` leaves None are the robot's (`scaled_gains`). World: the first motion's support sole
        frame at t = 0. `push`: a disturbance on the pelvis (`Push`), none by default. `placements`: per
        motion the (x m, y m, yaw rad) of its support sole frame in that world, where it was planned to stand
        (a walk planned in the loop, `safemotion.simulate.loop`); None: each where the previous planned it."""
        start = time.perf_counter()
        controller = controller.for_robot(self.robot, self.workspace)
        dt = self.options.timestep_s
        stitched = self.stitch(self._motions(motion, hold_s), dt, placements)
        n_total = stitched.n_samples + int(round(hold_s / dt))
        data = self.start(stitched.first, stitched.plan["q"][0])
        recorder = Recorder(self, stitched, data, record_every, n_total)
        law, model, qpos, qvel, ctrl = (
            TorqueLaw(controller, self.tau_max),
            self.model,
            data.qpos,
            data.qvel,
            data.ctrl,
        )
        self._servo(controller)
        pushed = (
            (int(round(push.at_s / dt)), int(round((push.at_s + push.duration_s) / dt)), push.force())
            if push
            else (-1, -1, None)
        )
        q, dq, command = (
            np.empty(len(self.qpos)),
            np.empty(len(self.qvel)),
            np.empty(len(self.qpos)),
        )  # the leg joints' state, refilled each step; the actuators' input
        for k, (q_ref, dq_ref, ff) in enumerate(stitched.references(n_total)):
            qpos.take(self.qpos, out=q)
            qvel.take(self.qvel, out=dq)
            _, worst, clipped = law(q_ref, dq_ref, ff, q, dq)  # what the actuators will apply: its measures
            law.command(q_ref, dq_ref, ff, out=command)
            ctrl[self.actuators] = command
            recorder.observe(k, data, q_ref, q, worst, clipped)
            if k == pushed[0]:
                data.xfrc_applied[self.base_body, :3] = pushed[2]
            elif k == pushed[1]:
                data.xfrc_applied[self.base_body, :3] = 0.0
            mujoco.mj_step(model, data)
        return self._summary(recorder, controller, hold_s, start)

    def _servo(self, controller: Controller) -> None:
        """The leg actuators as `controller`'s PD: force = input − kp q − kd q̇ (input = `TorqueLaw.command`),
        clamped at ±tau_max unless `clip` is off. The same torque as `TorqueLaw` at the step's start state;
        MuJoCo's implicitfast integrator takes the −kd q̇ term implicitly, so a large kd on a light link
        (G1's foot: 3e-4 kg·m²) stays stable at 0.1 ms, where an explicit one diverges past kd·dt/I = 2."""
        m, a = self.model, self.actuators
        m.actuator_biasprm[a, :3] = [0.0, -controller.kp, -controller.kd]
        m.actuator_forcelimited[a] = 1 if controller.clip else 0

    def _motions(self, motion, hold_s: float) -> list:
        """`motion` (one or a list) for this robot, once the replay it asks for is checked to be feasible."""
        dt = self.options.timestep_s
        given = motion if isinstance(motion, (list, tuple)) else [motion]
        motions = [x.for_robot(self.robot) for x in given]
        if not motions:
            raise InvalidInput("nothing to replay: no motion given")
        if not (math.isfinite(hold_s) and 0 <= hold_s <= MAX_HOLD_S):
            raise InvalidInput(f"hold_s must be a number of seconds in [0, {MAX_HOLD_S:g}], got {hold_s!r}")
        n_steps = (sum(mo.duration for mo in motions) + hold_s) / dt
        if not n_steps <= MAX_STEPS:
            raise InvalidInput(
                f"the replay would take {n_steps:.3g} physics steps of {dt * 1000:g} ms; at most "
                f"{MAX_STEPS} (a larger timestep or a shorter hold)"
            )
        return motions

    def samples(self, motion, dt: float, after=None) -> dict[str, np.ndarray]:
        """`_plan` of `motion` every `dt` s of [0, T] (its end included); after the piece `after` of the
        motion before, without its first sample (that motion's last), once it is checked to start in the
        posture `after` ends in (within 1e-6 rad)."""
        n = int(math.floor(motion.duration / dt + 1e-9)) + 1
        piece = self._plan(motion, np.minimum(np.arange(n) * dt, motion.duration))
        if after is None:
            return piece
        gap = np.abs(piece["q"][0] - after["q"][-1]).max()
        if gap > 1e-6:
            raise InvalidInput(f"a motion does not start where the one before ends ({gap:.2e} rad apart)")
        return {k: v[1:] for k, v in piece.items()}

    def stitch(self, motions: list, dt: float, placements: list | None = None) -> Stitched:
        """`motions` one after another, sampled every `dt` s (see `Stitched`; `samples`), placed by
        `placements` (see `run`) or each where the previous one planned its support sole."""
        if placements is not None and len(placements) != len(motions):
            raise InvalidInput(f"{len(placements)} placements for {len(motions)} motions")
        pieces, offset, placed = [], 0.0, [np.zeros(3)]
        for i, mo in enumerate(motions):
            try:
                piece = self.samples(mo, dt, pieces[-1] if i else None)
            except InvalidInput as exc:
                raise InvalidInput(f"motion {i + 1}: {exc}") from None
            if placements is not None:
                placed.append(np.asarray(placements[i], float))
            elif i:
                if mo.support == motions[i - 1].support:
                    placed.append(placed[-1])
                else:  # it stands on the other sole of the previous motion, where that one planned it (world)
                    placed.append(_planar(pieces[-1]["swing_position"][-1], pieces[-1]["swing_rotation"][-1]))
            pieces.append(_to_world(piece, placed[-1]))
            offset += mo.duration
        keys = ("q", "dq", "tau", "zmp", "swing_position", "swing_rotation")
        plan = {k: np.concatenate([p[k] for p in pieces]) for k in keys}
        ends = np.cumsum([len(p["q"]) for p in pieces]) - 1
        return Stitched(motions, plan, ends, len(pieces[0]["q"]), offset)

    def _summary(self, rec: Recorder, controller: Controller, hold_s: float, start: float) -> Simulation:
        """The `Simulation` of a finished replay from what `rec` measured (`start`: its perf_counter)."""
        s = {k: np.array(v) for k, v in rec.series.items()}
        m, st = self.model, rec.stitched
        T, T0 = st.duration_s, st.first.duration
        weight = float(np.sum(m.body_mass)) * float(np.linalg.norm(m.opt.gravity))
        episodes = {
            f: _episodes_slip(s[f"xy_{f}"], s[f"yaw_{f}"], s[f"fz_{f}"] >= LOADED_SHARE * weight)
            for f in ("right", "left")
        }
        # the CoP against the plan while the floor carries the robot: not at t = 0, the contact forces still
        # building up (a G1 kick: 230 mm there, 14.8 mm RMS with it, 0.76 mm without)
        in_motion = (s["t"] <= T) & (s["fz_right"] + s["fz_left"] >= 0.5 * weight)
        cop_err = np.linalg.norm(s["cop"][in_motion] - s["zmp"][in_motion], axis=1)
        cop_err = cop_err[np.isfinite(cop_err)]
        drop = FALL_DROP_M * proportions(self.robot).leg  # a G1's planned stances differ by 3 cm of pelvis
        fell = bool(np.max(s["base_drop"]) > drop or np.max(s["base_tilt"]) > FALL_TILT_DEG)
        middle = (s["t"] >= T0 / 3) & (s["t"] <= 2 * T0 / 3)
        early, force = _touchdown(rec, s, T0)
        impact_error, impact_speed = _impact(rec)
        landing, landing_yaw = _landing_error(rec.landed, st.plan, st.n_first)
        return Simulation(
            fell=fell,
            support_tilt_max_deg=float(np.max(s["tilt"])),
            support_slip_max_mm=float(np.max(s["slip"]) * 1e3),
            support_yaw_max_deg=float(np.max(np.abs(s["yaw"]))),
            cop_vs_zmp_rms_mm=float(np.sqrt(np.mean(cop_err**2)) * 1e3) if cop_err.size else math.nan,
            tracking_error_max_deg=float(np.degrees(np.max(np.abs(s["q_err"])))),
            torque_ratio_max=float(np.max(s["ratio"])),
            saturated_fraction=rec.saturated / rec.n_total,
            base_drop_max_mm=float(np.max(s["base_drop"]) * 1e3),
            base_tilt_max_deg=float(np.max(s["base_tilt"])),
            swing_touchdown_s=rec.touchdown,
            touchdown_early_ms=early,
            touchdown_force_max_n=force,
            swing_floor_force_mid_max_n=float(np.max(s["swing_fz"][middle])) if np.any(middle) else 0.0,
            impact_error_mm=impact_error,
            impact_speed_m_s=impact_speed,
            landing_error_mm=landing,
            landing_yaw_error_deg=landing_yaw,
            placed_slip_max_mm=rec.placed_slip * 1e3,
            placed_yaw_max_deg=rec.placed_yaw,
            support_slip_loaded_max_mm=episodes[rec.support][0] * 1e3,
            placed_slip_loaded_max_mm=episodes[rec.swing][0] * 1e3,
            loaded_slip_max_mm=max(v[0] for v in episodes.values()) * 1e3,
            loaded_yaw_max_deg=max(v[1] for v in episodes.values()),
            landings=rec.landings,
            duration_s=T,
            hold_s=hold_s,
            controller=controller.to_dict(),
            model=self._model_record(),
            seconds=time.perf_counter() - start,
            series=s,
        )

    def _model_record(self) -> dict:
        """The simulation's `model` record: engine, options, friction coefficient, total mass (kg)."""
        return {
            "engine": f"MuJoCo {mujoco.__version__}",
            **self.options.to_dict(),
            "friction": self.options.mu_scale * self.robot.mu,
            "mass_kg": float(np.sum(self.model.body_mass)),
            "free_base": True,
            "collision": "one box per sole, floor plane",
        }

    def sole_pose(self, data, foot: str) -> tuple[np.ndarray, float]:
        """World position (m) and yaw (rad) of `foot`'s sole frame now."""
        site = self.sole_site[foot]
        r = data.site_xmat[site].reshape(3, 3)
        return data.site_xpos[site].copy(), math.atan2(r[1, 0], r[0, 0])

    def point_state(self, data, swing: str, impact: dict) -> tuple[np.ndarray, np.ndarray]:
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


def _touchdown(rec: Recorder, s: dict, T0: float) -> tuple[float | None, float | None]:
    """(how early the swing sole touched the floor before the first motion's end T0 (ms), the largest
    floor force on it (N) in the 50 ms after), or (None, None) when it did not touch; `s` the series."""
    if rec.touchdown is None:
        return None, None
    early = (T0 - rec.touchdown) * 1e3
    near = (s["t"] >= rec.touchdown) & (s["t"] <= rec.touchdown + 0.05)
    return early, float(np.max(s["swing_fz"][near]))


def _impact(rec: Recorder) -> tuple[float | None, float | None]:
    """(distance (mm) of the measured impact point from the planned target, its speed (m/s, world x)), or
    (None, None) without an impact."""
    if rec.impact_point is None:
        return None, None
    target = np.asarray(rec.impact["target_support_sole_m"])  # support sole frame at t = 0 = world
    return float(np.linalg.norm(rec.impact_point - target) * 1e3), float(rec.impact_velocity[0])


def _landing_error(landed: tuple[np.ndarray, float], plan: dict, n_first: int) -> tuple[float, float]:
    """Distance (mm) and yaw difference (deg) of the swing sole at the first motion's end from its plan."""
    planned = plan["swing_position"][n_first - 1]
    r_plan = plan["swing_rotation"][n_first - 1].reshape(3, 3)
    landing = float(np.linalg.norm(landed[0] - planned) * 1e3)
    return landing, abs(math.degrees(landed[1] - math.atan2(r_plan[1, 0], r_plan[0, 0])))


def _combined_cop(forces: dict[str, list[float]]) -> tuple[float, float]:
    """Centre of pressure (x, y) m, world, of the floor on both soles together, from `Replay.sole_forces`
    (NaN without load); a sole carrying ≤ 1e-9 N counts at the origin, with its negligible weight."""
    (fa, *ma), (fb, *mb) = forces["right"], forces["left"]
    total = fa + fb
    if total <= 1e-9:
        return math.nan, math.nan
    ca_ = [m / fa for m in ma] if fa > 1e-9 else [0.0, 0.0]
    cb = [m / fb for m in mb] if fb > 1e-9 else [0.0, 0.0]
    return (fa * ca_[0] + fb * cb[0]) / total, (fa * ca_[1] + fb * cb[1]) / total


def _norm2(dx: float, dy: float) -> float:
    """|(dx, dy)|, the same floating-point operations as numpy.linalg.norm of the pair."""
    return math.sqrt(dx * dx + dy * dy)


class Recorder:
    """What a replay measures while it runs: every `record_every` physics steps (and at the last) one sample
    of the series below (world frame, SI units or degrees as named); at each single-support motion's end its
    landing; the swing sole's drift once the first motion put it down, its touch-down, the impact point.
    Each physics step costs it a few float operations; the series are plain lists of floats (and arrays)."""

    SERIES = (
        "t",
        "q_err",
        "ratio",
        "tilt",
        "slip",
        "yaw",
        "cop",
        "zmp",
        "base_drop",
        "base_tilt",
        "swing_fz",
        "support_fz",
        "placed_slip",
        "xy_right",
        "xy_left",
        "yaw_right",
        "yaw_left",
        "fz_right",
        "fz_left",
        "base_pose",
        "q",
    )

    def __init__(
        self, replay: Replay, stitched: Stitched, data: mujoco.MjData, record_every: int, n_total: int
    ):
        first, self.dt = stitched.first, replay.options.timestep_s
        self.replay, self.stitched, self.record_every, self.n_total = replay, stitched, record_every, n_total
        self.support, self.swing = first.support, "left" if first.support == "right" else "right"
        self.site_xpos, self.site_xmat = data.site_xpos, data.site_xmat  # views on MjData's own arrays
        self.swing_site = replay.sole_site[self.swing]
        self.base0 = data.xpos[replay.base_body].copy()
        self.sole0 = data.site_xpos[replay.sole_site[first.support]].copy()
        self.sole0_xy = tuple(self.sole0[:2].tolist())
        self.base_axis0 = data.xmat[replay.base_body].reshape(3, 3)[:, 2].copy()
        self.impact = first.task.get("impact") if first.task else None
        self.k_impact = int(round(self.impact["tau"] * stitched.duration_s / self.dt)) if self.impact else -1
        self.ends = set(stitched.ends.tolist())
        self.events = {self.k_impact, stitched.n_first - 1, *self.ends}  # steps with something to note
        self.series: dict[str, list] = {k: [] for k in self.SERIES}
        self.landings: list[dict] = []  # per single-support motion: its swing sole at its end vs the plan
        self.saturated, self.touchdown, self.lifted = 0, None, False
        self.impact_point = self.impact_velocity = None
        self.landed = None  # (position, yaw) of the swing sole at the end of the first motion
        self.landed_xy = (math.nan, math.nan)  # its (x, y) (m), floats
        self.placed_slip = self.placed_yaw = 0.0
        self.drift = math.nan  # the swing sole's distance (m) from where the first motion landed it

    def observe(
        self, k: int, data: mujoco.MjData, q_ref: np.ndarray, q: np.ndarray, worst: float, clipped: bool
    ) -> None:
        """Physics step `k`, before it is taken: `worst` = max |torque demanded| / tau_max over the joints,
        `clipped`: some joint's torque was clipped."""
        self.saturated += clipped
        if k in self.events:
            self._event(k, data)
        if self.landed is not None:
            self._placed_drift()
        if k % self.record_every == 0 or k == self.n_total - 1:
            self._sample(k, data, q_ref, q, worst)

    def _event(self, k: int, data: mujoco.MjData) -> None:
        """At step `k`: the impact point, the first motion's landed swing sole, a motion's end (landing)."""
        if k == self.k_impact:
            self.impact_point, self.impact_velocity = self.replay.point_state(data, self.swing, self.impact)
        if k == self.stitched.n_first - 1:
            self.landed = self.replay.sole_pose(data, self.swing)
            self.landed_xy = tuple(self.landed[0][:2].tolist())
        if k in self.ends:
            self._landing(k, data)

    def _landing(self, k: int, data: mujoco.MjData) -> None:
        """At the end (step `k`) of a single-support motion: its swing sole against where it was planned."""
        st = self.stitched
        i = int(np.searchsorted(st.ends, k))
        if (st.motions[i].task or {}).get("phase", "single") != "single":
            return
        foot = "left" if st.motions[i].support == "right" else "right"
        pos, yaw = self.replay.sole_pose(data, foot)
        want = _planar(st.plan["swing_position"][k], st.plan["swing_rotation"][k])
        self.landings.append(
            {
                "motion": i,
                "foot": foot,
                "error_mm": float(np.linalg.norm(pos[:2] - want[:2]) * 1e3),
                "yaw_error_deg": abs(math.degrees(math.remainder(yaw - want[2], 2 * math.pi))),
            }
        )

    def _placed_drift(self) -> None:
        """The swing sole's distance (m) from where the first motion landed it, and the largest drift and turn
        (deg) so far updated."""
        x, y, _ = self.site_xpos[self.swing_site].tolist()
        r = self.site_xmat[self.swing_site]
        (x0, y0), yaw0 = self.landed_xy, self.landed[1]
        self.drift = _norm2(x - x0, y - y0)
        self.placed_slip = max(self.placed_slip, self.drift)
        self.placed_yaw = max(self.placed_yaw, abs(math.degrees(math.atan2(r[3], r[0]) - yaw0)))

    def _sample(self, k: int, data: mujoco.MjData, q_ref: np.ndarray, q: np.ndarray, worst: float) -> None:
        """One sample of every series at step `k`; the swing sole's touch-down: its first contact after it
        lifted off."""
        rec, plan = self.series, self.stitched.plan
        rec["t"].append(k * self.dt)
        rec["q_err"].append(q - q_ref)
        rec["ratio"].append(worst)
        rec["zmp"].append(plan["zmp"][k] if k < self.stitched.n_samples else np.full(2, np.nan))
        rec["base_pose"].append(data.qpos[:7].copy())  # x, y, z, qw, qx, qy, qz (MuJoCo), world
        rec["q"].append(q.copy())
        rec["placed_slip"].append(self.drift)
        self._sample_support()
        self._sample_base(data)
        forces = self.replay.sole_forces(data)
        rec["cop"].append(_combined_cop(forces))
        rec["swing_fz"].append(forces[self.swing][0])
        rec["support_fz"].append(forces[self.support][0])
        for foot in ("right", "left"):
            site = self.replay.sole_site[foot]
            x, y, _ = self.site_xpos[site].tolist()
            r = self.site_xmat[site]
            rec[f"xy_{foot}"].append((x, y))
            rec[f"yaw_{foot}"].append(math.atan2(r[3], r[0]))
            rec[f"fz_{foot}"].append(forces[foot][0])
        if self.site_xpos[self.swing_site][2] > LIFTED_M:
            self.lifted = True
        elif self.lifted and self.touchdown is None and rec["swing_fz"][-1] > 0:
            self.touchdown = k * self.dt

    def _sample_support(self) -> None:
        """The support sole's tilt (deg), slip from its start (m) and yaw (deg) now."""
        site = self.replay.sole_site[self.support]
        x, y, _ = self.site_xpos[site].tolist()
        r = self.site_xmat[site].tolist()  # row-major rotation: r[8] = R[2, 2], r[3] = R[1, 0]
        self.series["tilt"].append(math.degrees(math.acos(min(1.0, abs(r[8])))))
        self.series["slip"].append(_norm2(x - self.sole0_xy[0], y - self.sole0_xy[1]))
        self.series["yaw"].append(math.degrees(math.atan2(r[3], r[0])))

    def _sample_base(self, data: mujoco.MjData) -> None:
        """The free base's drop below its start (m) and the tilt of its z axis from its start (deg) now."""
        body = self.replay.base_body
        self.series["base_drop"].append(float(self.base0[2] - data.xpos[body, 2]))
        r, a0 = data.xmat[body].tolist(), self.base_axis0.tolist()  # its z axis: r[2], r[5], r[8]
        cos = r[2] * a0[0] + r[5] * a0[1] + r[8] * a0[2]
        self.series["base_tilt"].append(math.degrees(math.acos(min(1.0, cos))))


def simulate(
    robot: Robot,
    motion: Motion,
    controller: Controller = Controller(),
    options: PhysicsOptions = PhysicsOptions(),
    hold_s: float = 1.0,
) -> Simulation:
    """Replay `motion` on `robot` in MuJoCo (see module); build a `Replay` to reuse the model."""
    return Replay(robot, options).run(motion, controller, hold_s)
