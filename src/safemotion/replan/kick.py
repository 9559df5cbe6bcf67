"""Fast re-planning of the kick inside proven-safe parameter boxes (docs/SPEC.md §5, thesis §5.3–5.4).

Offline, `box_kick` plans a certified kick for a ball position (x, h) *with room for a box* and
proves the largest box it can around it (`replan.box`); an `Atlas` holds several such boxes at a
grid of ball positions. Online, `Replanner.solve` moves only the box's parameters so that the swing
foot's contact point is at the new target at T/2: kinematics only (a Gauss–Newton least-squares
solve with the box as bounds), no constraint is evaluated — any X̂ in a box is covered by its
certificate.

Why the box kicks have a fixed, longer duration (default 1.5 s): the box parameters are the middle
B-spline coefficients, whose effect on accelerations scales as 1/T²; around the energy-optimal kick
(T ≈ 0.24 s) a change of 0.01 rad moves torques and the ZMP by ~half their range, so no box of
useful size exists there. See the issue notes for the measured trade-off.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import lsq_linear

from safemotion.certify.binding import canonical
from safemotion.certify.constraints import DEFAULT_SAFETY, Safety
from safemotion.errors import InvalidInput, SafeMotionError
from safemotion.io import json_ready, read_document, write_document
from safemotion.model.quantities import build_model
from safemotion.plan.methods import exchange
from safemotion.plan.problem import Problem
from safemotion.replan.box import ParameterBox, box_margins, box_parameters, feasible_box
from safemotion.replan.coverage import CORNERS, CoverageMap, blend
from safemotion.robot import registry
from safemotion.robot.identity import model_hash
from safemotion.robot.load import Robot
from safemotion.robot.proportions import proportions
from safemotion.robot.workspace import Workspace
from safemotion.tasks.kick import kick_scale, kick_target, kick_task, point_state
from safemotion.tasks.step import lateral_offset
from safemotion.trajectory.bspline import SplineBasis
from safemotion.trajectory.motion import Motion

BOX_DURATION = 1.5  # s, T of the box kicks
BOX_ROOM = 0.03  # rad: the centre is planned with first-order room for X̃ ± BOX_ROOM on the box parameters
POSITION_TOLERANCE = 1e-5  # m: a re-plan must put the contact point this close to the target
FAST_ITERATIONS = 15  # Gauss–Newton iterations in a covered cell's box before its proven witness is taken
# The shipped HOAP-3 atlas (m): a box (7 parameters) reaches a slanted band of ball positions ≈ ±6 mm in x
# and ±1.5 mm in h about its line h − h₀ ≈ 0.4 (x − x₀); centres every 8 mm in x and 2 mm in h cover the
# rectangle x ∈ [−1, 5] cm, h ∈ [2, 3.7] cm (`COVERAGE_RECTANGLE`); the build then fills what is left.
ATLAS_POSITIONS = [
    (round(-0.010 + 0.008 * i, 4), round(0.018 + 0.002 * j, 4)) for i in range(8) for j in range(11)
]
COVERAGE_RECTANGLE = ((-0.010, 0.050), (0.020, 0.037))  # (x range, h range), m: covered with no hole


@dataclass(frozen=True)
class AtlasLayout:
    """Where a robot's atlas build puts its first boxes, and the rectangle of ball positions its coverage map
    must cover with no hole (m; `library.atlas.build_covering_atlas`)."""

    positions: list[tuple[float, float]]
    rectangle: tuple[tuple[float, float], tuple[float, float]]  # (x range, h range)


def atlas_layout(robot: Robot) -> AtlasLayout:
    """The robot's own layout (`RobotSpec.kick_atlas_layout`: a lattice of centres and a rectangle, chosen
    from the reach of its boxes), else HOAP-3's (`ATLAS_POSITIONS`, `COVERAGE_RECTANGLE`) × its leg ratio
    — exactly HOAP-3's on HOAP-3. (A box's reach does not scale with the leg: on the G1 it is ±11 mm in x
    but only ±1 mm in h, so HOAP-3's layout scaled would leave bands of holes for the build to fill.)"""
    spec = robot.spec
    own = None if spec is None else spec.kick_atlas_layout
    if own is None:
        leg = proportions(robot).leg
        return AtlasLayout(
            [(round(x * leg, 4), round(h * leg, 4)) for x, h in ATLAS_POSITIONS],
            (
                (COVERAGE_RECTANGLE[0][0] * leg, COVERAGE_RECTANGLE[0][1] * leg),
                (COVERAGE_RECTANGLE[1][0] * leg, COVERAGE_RECTANGLE[1][1] * leg),
            ),
        )
    (x0, dx, nx), (h0, dh, nh) = own["x_m"], own["h_m"]
    positions = [(round(x0 + dx * i, 4), round(h0 + dh * j, 4)) for i in range(nx) for j in range(nh)]
    (a, b), (c, d) = own["rectangle"]
    return AtlasLayout(positions, ((a, b), (c, d)))


class OutsideBoxes(SafeMotionError):
    """No box of the atlas holds a motion that meets the requested ball position."""


def box_duration(robot: Robot) -> float:
    """T (s) of `robot`'s box kicks: BOX_DURATION (HOAP-3's) × its time ratio √leg (`robot.proportions`),
    so that its accelerations keep their share of its limits; exactly BOX_DURATION on HOAP-3."""
    return BOX_DURATION * proportions(robot).time


def box_kick(
    robot: Robot,
    x: float,
    h: float,
    support: str = "right",
    duration: float | None = None,
    room: float = BOX_ROOM,
    progress=lambda _: None,
    expand: bool = False,
):
    """Plan the certified kick for (x, h) with room for a box, and prove its box (with `expand`, also
    expanded face by face: the thesis's tables; it gained nothing on 83 of the atlas's 93 boxes and
    ≤ 0.2 % on the rest, for 15 of a proof's 37 slope enclosures). `duration` None: `box_duration(robot)`;
    ball and impact speed: the robot's (`tasks.kick.kick_scale`). Returns (problem, plan result, box
    before, box after expansion — the same box without `expand`)."""
    duration = box_duration(robot) if duration is None else duration
    task = kick_task(robot, x, h, support, duration=duration)
    problem = Problem.build(robot, task)
    names, indices = box_parameters(robot.leg_joints, support, n_coefficients=task.n_coefficients)
    progress(f"kick x={x * 100:.1f} cm h={h * 100:.1f} cm: plain optimum")
    first = exchange(problem)
    coefficient_room = np.zeros(problem.n_x)
    coefficient_room[indices] = room
    progress(f"kick x={x * 100:.1f} cm h={h * 100:.1f} cm: optimum with room for ±{room} rad")
    result = exchange(
        replace(problem, room=coefficient_room),
        margin=box_margins(problem, first.motion.parameters, indices, room),
        x0=first.motion.parameters,
        accept=1.0,
    )
    if not result.certified:
        raise SafeMotionError(
            f"the box centre for x={x}, h={h} is not certified ({result.certificate.status})"
        )
    before, after = feasible_box(
        problem.certifier, result.motion.parameters, indices, names, do_expand=expand, progress=progress
    )
    return problem, result, before, after


@dataclass
class AtlasEntry:
    x_m: float
    h_m: float
    energy_j: float  # of the box centre
    box: ParameterBox
    before: ParameterBox | None = None  # the box before expansion (for the tables)
    raw: dict | None = field(
        default=None, repr=False, compare=False
    )  # as read or sealed: written back unchanged

    def to_dict(self) -> dict:
        if self.raw is not None:
            return self.raw
        return {
            "x_m": self.x_m,
            "h_m": self.h_m,
            "energy_j": self.energy_j,
            "box": self.box.to_dict(),
            "before_expansion": (
                {
                    "lower_offset": self.before.lower_offset.tolist(),
                    "upper_offset": self.before.upper_offset.tolist(),
                }
                if self.before
                else None
            ),
        }

    def sealed(self, robot: Robot, support: str, duration: float, speed: float) -> "AtlasEntry":
        """This entry, just proven by this process, with its proof bound to its content (`entry_digest`)."""
        d = json_ready(self.to_dict())
        d["binding"] = {
            "sha256": entry_digest(model_hash(robot), support, duration, speed, d),
            "model_hash": model_hash(robot),
        }
        return replace(self, raw=d)

    @staticmethod
    def from_dict(d: dict) -> "AtlasEntry":
        try:
            box = ParameterBox.from_dict(d["box"])
            b = d.get("before_expansion")
            before = (
                ParameterBox(
                    box.centre,
                    box.indices,
                    box.names,
                    np.array(b["lower_offset"], float),
                    np.array(b["upper_offset"], float),
                )
                if b
                else None
            )
            return AtlasEntry(float(d["x_m"]), float(d["h_m"]), float(d["energy_j"]), box, before, raw=d)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise InvalidInput(f"malformed kick atlas entry: {type(exc).__name__}: {exc}") from None


def entry_digest(model: str, support: str, duration: float, speed: float, entry: dict) -> str:
    """SHA-256 of the robot model hash, the atlas's kick (support, T, impact speed, contact, safety) and the
    entry as written (centre, box, its certificate) minus its binding: what the box's proof depends on."""
    content = {
        "model_hash": model,
        "support": support,
        "duration_s": float(duration),
        "speed_m_s": float(speed),
        "contact": "cone",
        "safety": DEFAULT_SAFETY.to_dict(),
        "entry": {k: v for k, v in entry.items() if k != "binding"},
    }
    return hashlib.sha256(canonical(content)).hexdigest()


@dataclass(frozen=True)
class AtlasCheck:
    """Checks of an atlas file's fields (see `Atlas.from_dict`): each error names the file (`where`), the
    field, its value (80 characters at most) and what was expected."""

    where: str

    def bad(self, field_: str, value, expected: str) -> InvalidInput:
        return InvalidInput(f"{self.where}: {field_} is {value!r:.80}; expected {expected}")

    def number(self, field_: str, value, positive: bool = False) -> float:
        """`value` as a float, once it is checked to be a finite number (and > 0 if `positive`)."""
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not np.isfinite(value)
            or (positive and value <= 0)
        ):
            raise self.bad(field_, value, "a finite number" + (" > 0" if positive else ""))
        return float(value)

    def entries(self, raw) -> list[AtlasEntry]:
        """The atlas's boxes: a non-empty list, every box with as many parameters as the first."""
        if not isinstance(raw, list) or not raw:
            raise self.bad("entries", raw, "a non-empty list of boxes")
        entries, size = [], None
        for i, e in enumerate(raw):
            at = f"entries[{i}]"
            if not isinstance(e, dict) or not isinstance(e.get("box"), dict):
                raise self.bad(
                    at,
                    e,
                    "an object {x_m, h_m, energy_j, box: {centre, indices, names, "
                    "lower_offset, upper_offset}}",
                )
            for key in ("x_m", "h_m", "energy_j"):
                self.number(f"{at}.{key}", e.get(key))
            size, n_indices = self.box(at, e["box"], size)
            before = e.get("before_expansion")
            if before is not None and not (
                isinstance(before, dict)
                and all(
                    isinstance(before.get(k), list) and len(before[k]) == n_indices
                    for k in ("lower_offset", "upper_offset")
                )
            ):
                raise self.bad(
                    f"{at}.before_expansion",
                    before,
                    f"null or {{lower_offset, upper_offset}}: {n_indices} each",
                )
            try:
                entries.append(AtlasEntry.from_dict(e))
            except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
                raise InvalidInput(
                    f"{self.where}: {at}.box.certificate is malformed ({type(exc).__name__}: {exc})"
                ) from None
        return entries

    def box(self, at: str, box: dict, size: int | None) -> tuple[int, int]:
        """(parameters, box parameters) of the box of entry `at`: its centre has `size` numbers (12·Ns + 1;
        any if None), its indices are distinct coefficient positions, one name and two offsets (rad, ≥ 0)
        per index."""
        vectors = {}
        for key in ("centre", "indices", "lower_offset", "upper_offset"):
            v = box.get(key)
            if not isinstance(v, list) or not all(
                not isinstance(x, bool) and isinstance(x, (int, float)) and np.isfinite(x) for x in v
            ):
                raise self.bad(f"{at}.box.{key}", v, "a list of finite numbers")
            vectors[key] = v
        centre, indices = vectors["centre"], vectors["indices"]
        size = len(centre) if size is None else size
        if len(centre) != size or (size - 1) % 12 or size < 13:
            raise self.bad(
                f"{at}.box.centre", f"{len(centre)} numbers", f"12·Ns + 1 numbers, as entries[0] ({size})"
            )
        if (
            not indices
            or not all(isinstance(k, int) and 0 <= k < size - 1 for k in indices)
            or len(set(indices)) != len(indices)
        ):
            raise self.bad(
                f"{at}.box.indices", indices, f"distinct integers in [0, {size - 2}] (coefficient positions)"
            )
        names = box.get("names")
        if (
            not isinstance(names, list)
            or len(names) != len(indices)
            or len(vectors["lower_offset"]) != len(indices)
            or len(vectors["upper_offset"]) != len(indices)
        ):
            raise self.bad(
                f"{at}.box", "names/lower_offset/upper_offset", f"{len(indices)} each, one per index"
            )
        if min(vectors["lower_offset"] + vectors["upper_offset"]) < 0:
            raise self.bad(f"{at}.box offsets", "a negative offset", "offsets ≥ 0 (rad)")
        return size, len(indices)

    def coverage(self, c, n_entries: int) -> CoverageMap:
        """The coverage map: nested lists of numbers on an increasing grid, each cell's box −1 (none) or an
        entry index."""

        def leaves(v):
            return [x for item in v for x in leaves(item)] if isinstance(v, list) else [v]

        for key in ("x_m", "h_m", "box", "bound_m"):
            if (
                not isinstance(c, dict)
                or not isinstance(c.get(key), list)
                or not all(
                    (x is None and key == "bound_m")
                    or (not isinstance(x, bool) and isinstance(x, (int, float)))
                    for x in leaves(c[key])
                )
            ):
                raise self.bad(
                    f"coverage.{key}", c.get(key) if isinstance(c, dict) else c, "a (nested) list of numbers"
                )
        try:
            coverage = CoverageMap.from_dict(c)
        except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as exc:
            raise InvalidInput(
                f"{self.where}: coverage is malformed ({type(exc).__name__}: {exc}); expected "
                "{x_m, h_m, box, bound_m, tolerance_m}"
            ) from None
        n_h, n_x = coverage.h.size - 1, coverage.x.size - 1
        if (
            coverage.x.ndim != 1
            or coverage.h.ndim != 1
            or n_h < 1
            or n_x < 1
            or coverage.box.shape != (n_h, n_x)
            or coverage.bound.shape != (n_h, n_x)
            or not (np.all(np.diff(coverage.x) > 0) and np.all(np.diff(coverage.h) > 0))
        ):
            raise InvalidInput(
                f"{self.where}: coverage grid is malformed; expected increasing x_m, h_m and "
                "box, bound_m of (len(h_m) − 1) × (len(x_m) − 1)"
            )
        if coverage.box.size and not (coverage.box.min() >= -1 and coverage.box.max() < n_entries):
            raise self.bad(
                "coverage.box",
                f"entries from {coverage.box.min()} to {coverage.box.max()}",
                f"−1 (none) or an entry index in [0, {n_entries - 1}]",
            )
        return coverage


@dataclass
class Atlas:
    """Certified boxes around kicks at several ball positions (one robot, support, duration)."""

    robot: str
    support: str
    duration: float
    speed: float
    entries: list[AtlasEntry] = field(default_factory=list)
    coverage: CoverageMap | None = (
        None  # which box re-plans each cell of a rectangle, proven (`replan.coverage`)
    )
    ball_diameter: float | None = None  # m, the ball of the coverage map; None: the robot's (`kick_scale`)

    def save(self, path: str | Path) -> Path:
        return write_document(
            path,
            "kick_atlas",
            {
                "robot": self.robot,
                "support": self.support,
                "duration_s": self.duration,
                "impact_speed_m_s": self.speed,
                **({} if self.ball_diameter is None else {"ball_diameter_m": self.ball_diameter}),
                "contact": "cone",
                "safety": DEFAULT_SAFETY.to_dict(),
                "entries": [e.to_dict() for e in self.entries],
                "coverage": self.coverage.to_dict() if self.coverage is not None else None,
            },
        )

    @staticmethod
    def load(path: str | Path) -> "Atlas":
        try:
            d = read_document(path, "kick_atlas")
        except InvalidInput as e:
            raise InvalidInput(f"cannot read the kick atlas: {e}") from None
        if d.get("contact") != "cone" or Safety.from_dict(d.get("safety")) != DEFAULT_SAFETY:
            raise InvalidInput(
                f"{path} was built under another contact model or safety margins "
                f"({d.get('contact', 'thesis')!r}, {d.get('safety')}); its boxes do not hold for "
                f"today's kick (cone, {DEFAULT_SAFETY.to_dict()}): rebuild it with "
                "`safemotion kick box --atlas --install`"
            )
        return Atlas.from_dict(d, str(path))

    @staticmethod
    def from_dict(d: dict, where: str = "kick atlas") -> "Atlas":
        """An atlas file's content, every field checked (`AtlasCheck`): errors name the field, the value,
        what was expected."""
        check = AtlasCheck(where)
        if not isinstance(d.get("robot"), str):
            raise check.bad("robot", d.get("robot"), "a robot name")
        if d.get("support") not in ("right", "left"):
            raise check.bad("support", d.get("support"), "'right' or 'left'")
        duration = check.number("duration_s", d.get("duration_s"), positive=True)
        speed = check.number("impact_speed_m_s", d.get("impact_speed_m_s"), positive=True)
        ball = d.get("ball_diameter_m")
        ball = None if ball is None else check.number("ball_diameter_m", ball, positive=True)
        entries = check.entries(d.get("entries"))
        coverage = check.coverage(d["coverage"], len(entries)) if d.get("coverage") else None
        return Atlas(d["robot"], d["support"], duration, speed, entries, coverage, ball)


def default_atlas_path(robot: str | None = None) -> Path:
    """The kick atlas shipped for bundled robot `robot` (None: the default robot; `robot.registry`); a robot
    without one is an `InvalidInput` saying how to build it."""
    spec = registry.default() if robot is None else registry.bundled(robot)
    if spec.kick_atlas is None:
        raise InvalidInput(
            f"no kick atlas is shipped for {spec.name!r}: build one with `safemotion kick box --robot "
            f"{spec.name} --atlas -o FOLDER` and pass --atlas FOLDER/kick_atlas.json"
        )
    return spec.kick_atlas


@dataclass
class Replan:
    x: np.ndarray  # X̂ (n_x,)
    entry: AtlasEntry
    position_error_m: float
    velocity_error_m_s: float
    iterations: int
    seconds: float


class Replanner:
    """Kinematics of the contact point at T/2 as a function of the box parameters, and the solve; its
    `workspace` keeps what `certified` builds (one per robot, as long as the replanner)."""

    def __init__(
        self,
        robot: Robot,
        atlas: Atlas,
        ball_diameter: float | None = None,
        workspace: Workspace | None = None,
    ):
        """`ball_diameter` (m) None: the atlas's, else the robot's (`tasks.kick.kick_scale`)."""
        if robot.name != atlas.robot:
            raise InvalidInput(f"atlas is for robot {atlas.robot!r}, not {robot.name!r}")
        if ball_diameter is None:
            ball_diameter = atlas.ball_diameter or kick_scale(robot).ball_diameter
        self.robot, self.atlas, self.ball_diameter = robot, atlas, ball_diameter
        self.workspace = Workspace.of(robot, workspace)
        model = model_hash(robot)
        self.unbound = [i for i, e in enumerate(atlas.entries) if not self._bound(e, model)]  # never used
        model = build_model(robot, atlas.support)
        values = model.values()
        self.lateral = lateral_offset(robot, atlas.support)
        contact, _ = kick_target(robot, 0.0, ball_diameter / 2, atlas.support, ball_diameter, self.lateral)
        state = point_state(contact)(values)
        self._f = ca.Function(
            "impact_state",
            [model.q, model.dq, model.ddq],
            [state, ca.jacobian(state, model.q), ca.jacobian(state, model.dq)],
        )
        self.contact_position = ca.Function(
            "contact_position", [model.q], [state[:3]]
        )  # m, support sole frame
        self.position_tolerance = POSITION_TOLERANCE
        self.basis = (
            SplineBasis(atlas.entries[0].box.centre.size // len(robot.leg_joints)) if atlas.entries else None
        )
        b = [self.basis.matrix(np.array([0.5]), d)[0] for d in range(2)] if self.basis else None
        self._b = b

    def _bound(self, entry: AtlasEntry, model: str) -> bool:
        """The entry's proof is bound to its content, this robot model and this atlas's kick."""
        d = entry.raw or {}
        b = d.get("binding") if isinstance(d, dict) else None
        return (
            isinstance(b, dict)
            and b.get("model_hash") == model
            and b.get("sha256")
            == entry_digest(model, self.atlas.support, self.atlas.duration, self.atlas.speed, d)
            and entry.box.certified
        )

    def usable(self) -> list[AtlasEntry]:
        """The entries whose proof is bound to their content (the others are never used)."""
        return [e for i, e in enumerate(self.atlas.entries) if i not in self.unbound]

    def target(self, x: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(contact point, swing sole frame; target, support sole frame) for a ball at (x, h), m."""
        return kick_target(self.robot, x, h, self.atlas.support, self.ball_diameter, self.lateral)

    def joint_angles(self, x: np.ndarray) -> np.ndarray:
        """q(T/2) (rad) of the parameter vector X: the only thing the contact point depends on."""
        return x[:-1].reshape(-1, self.basis.n_coefficients) @ self._b[0]

    def _state(self, x: np.ndarray, indices: np.ndarray):
        ns = self.basis.n_coefficients
        p = x[:-1].reshape(-1, ns)
        duration = x[-1]
        q, dq = p @ self._b[0], p @ self._b[1] / duration
        s, jq, jdq = self._f(q, dq, np.zeros_like(q))
        s, jq, jdq = np.asarray(s).ravel(), np.asarray(jq), np.asarray(jdq)
        joint, coef = indices // ns, indices % ns
        jac = jq[:, joint] * self._b[0][coef] + jdq[:, joint] * self._b[1][coef] / duration
        return s, jac

    def solve_in(self, entry: AtlasEntry, target: np.ndarray, velocity: np.ndarray, max_iter: int = 30):
        """Gauss–Newton inside one box: contact point at `target` (hard, weight 1e4 /m), velocity near
        `velocity` (weight 1 s/m) and the parameters near the centre (weight 1e-2 /rad)."""
        box = entry.box
        idx = box.indices
        lo, hi = box.lower[idx], box.upper[idx]
        x = box.centre.copy()
        z0 = x[idx].copy()
        w_p, w_v, w_r = 1e4, 1.0, 1e-2
        it, last = 0, np.inf
        for it in range(1, max_iter + 1):  # noqa: B007 — `it` is returned after the loop (iterations run)
            s, jac = self._state(x, idx)
            if last < 1e-7 and np.linalg.norm(s[:3] - target) <= 1e-3 * POSITION_TOLERANCE:
                break  # the contact point is there; further steps only polish the soft velocity term
            a = np.vstack([w_p * jac[:3], w_v * jac[3:], w_r * np.eye(idx.size)])
            r = np.concatenate([w_p * (target - s[:3]), w_v * (velocity - s[3:]), w_r * (z0 - x[idx])])
            z = x[idx]
            step = lsq_linear(a, r, bounds=(lo - z, hi - z), method="bvls").x
            x[idx] = np.clip(z + step, lo, hi)
            last = float(np.max(np.abs(step)))
        else:
            s, _ = self._state(x, idx)
        return x, float(np.linalg.norm(s[:3] - target)), float(np.linalg.norm(s[3:] - velocity)), it

    def solve(self, x: float, h: float) -> Replan:
        """X̂ for a ball at (x, h) m. Inside the atlas's coverage map: its proven box, where Gauss–Newton
        meets the target to POSITION_TOLERANCE or, failing that (a local solver), the map's own witness —
        the bilinear blend of the cell corners' solutions, proven within the map's tolerance (0.1 mm).
        Elsewhere: the first box, nearest centre first, whose solve meets the target."""
        start = time.perf_counter()
        if not self.atlas.entries:
            raise OutsideBoxes("the atlas holds no box")
        _, target = self.target(x, h)
        velocity = np.array([self.atlas.speed, 0.0, 0.0])
        proven = self.atlas.coverage.box_for(x, h) if self.atlas.coverage is not None else None
        if proven is not None and proven not in self.unbound:
            entry = self.atlas.entries[proven]
            xs, err_p, err_v, it = self.solve_in(entry, target, velocity, max_iter=FAST_ITERATIONS)
            if err_p > POSITION_TOLERANCE:
                xs, err_p, err_v = self._witness(entry, x, h, velocity)
            return Replan(xs, entry, err_p, err_v, it, time.perf_counter() - start)
        best = None
        usable = self.usable()
        if not usable:
            raise OutsideBoxes(
                f"no box of the atlas has its proof bound to its content ({len(self.unbound)} edited "
                "or unsealed): rebuild it with `safemotion kick box --atlas --install`"
            )
        for entry in sorted(usable, key=lambda e: (e.x_m - x) ** 2 + (e.h_m - h) ** 2):
            xs, err_p, err_v, it = self.solve_in(entry, target, velocity)
            if err_p <= POSITION_TOLERANCE:
                return Replan(xs, entry, err_p, err_v, it, time.perf_counter() - start)
            best = err_p if best is None else min(best, err_p)
        raise OutsideBoxes(
            f"ball at x = {x * 100:.2f} cm, h = {h * 100:.2f} cm is outside every box of the atlas "
            f"({len(usable)} usable boxes; nearest reach misses by {best * 1000:.2f} mm); plan it "
            "in full with `safemotion kick plan`"
        )

    def _witness(self, entry: AtlasEntry, x: float, h: float, velocity: np.ndarray):
        """(X, position error, velocity error) of the coverage proof's witness for (x, h): the corners of its
        cell solved in `entry`'s box, blended bilinearly (in the box: it is convex)."""
        cover = self.atlas.coverage
        i, j = cover.cell(x, h)
        corners = [
            self.solve_in(entry, self.target(cover.x[j + b], cover.h[i + a])[1], velocity)[0]
            for a, b in CORNERS
        ]
        w0 = (x - cover.x[j]) / (cover.x[j + 1] - cover.x[j])
        w1 = (h - cover.h[i]) / (cover.h[i + 1] - cover.h[i])
        xs = np.clip(blend(corners, w0, w1), entry.box.lower, entry.box.upper)
        s, _ = self._state(xs, entry.box.indices)
        return (
            xs,
            float(np.linalg.norm(s[:3] - self.target(x, h)[1])),
            float(np.linalg.norm(s[3:] - velocity)),
        )

    def full_plan(self, x: float, h: float):
        """The fallback outside every box: the atlas's kick task for (x, h) re-optimised in full and
        certified (exchange method), warm-started from the nearest box centre. Returns (PlanResult, the
        entry it started from); raises `InfeasibleTask` when IPOPT proves the task infeasible."""
        if not self.atlas.entries:
            raise OutsideBoxes("the atlas holds no box to start from")
        nearest = min(self.atlas.entries, key=lambda e: (e.x_m - x) ** 2 + (e.h_m - h) ** 2)
        task = kick_task(
            self.robot,
            x,
            h,
            self.atlas.support,
            duration=self.atlas.duration,
            speed=self.atlas.speed,
            ball_diameter=self.ball_diameter,
        )
        return exchange(Problem.build(self.robot, task), x0=nearest.box.centre), nearest

    def motion(self, result: Replan, x: float, h: float) -> Motion:
        """The re-planned motion, its task record (impact contract) and the box's provenance; no certificate
        (`certified` gives it one of its own)."""
        task = kick_task(
            self.robot,
            x,
            h,
            self.atlas.support,
            duration=self.atlas.duration,
            speed=self.atlas.speed,
            ball_diameter=self.ball_diameter,
            lateral=self.lateral,
        )
        ns = self.basis.n_coefficients
        box = result.entry.box
        return Motion.from_parameters(
            result.x,
            ns,
            robot=self.robot.description,
            support=self.atlas.support,
            joints=tuple(self.robot.leg_joints),
            fixed_joints=dict(self.robot.fixed_joints),
            task=task.describe(),
            solver={
                "method": "replan (kinematics only, inside a proven box)",
                "iterations": result.iterations,
                "seconds": result.seconds,
                "position_error_m": result.position_error_m,
                "velocity_error_m_s": result.velocity_error_m_s,
                "box": {
                    "x_m": result.entry.x_m,
                    "h_m": result.entry.h_m,
                    "names": box.names,
                    "lower": box.lower[box.indices].tolist(),
                    "upper": box.upper[box.indices].tolist(),
                },
            },
        )


def certified(robot: Robot, motion: Motion, workspace: Workspace | None = None):
    """(`motion` with a certificate of its own bound to it, that certificate): every constraint its kick task
    requires, under the task's safety — the re-planned motion proven again, not only covered by its box.
    Pass the `Replanner.workspace` to re-prove many: its certifier is built once."""
    from safemotion.certify.binding import bind, required_kinds
    from safemotion.certify.certificate import certify

    cert = certify(
        robot,
        motion,
        constraints=required_kinds(motion),
        safety=Safety.from_dict(motion.task.get("safety")),
        workspace=workspace,
    )
    return bind(robot, motion, cert), cert
