"""A motion: which robot, which support foot, the joint B-splines; its JSON form: docs/DESIGN.md §4.1."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from safemotion.errors import InvalidInput
from safemotion.io import FORMATS, check_kind, read_document, write_document
from safemotion.trajectory.bspline import AT_REST, DEGREE, REST, JointTrajectory, SplineBasis, check_ends


@dataclass(frozen=True)
class Motion:
    """Joint trajectories of the leg joints (`joints` order) while standing on `support`."""

    robot: str | dict  # a bundled name or a robot description (robot.load.Robot.description)
    support: str
    joints: tuple[str, ...]
    trajectory: JointTrajectory
    fixed_joints: dict[str, float] = field(default_factory=dict)
    task: dict[str, Any] = field(default_factory=dict)
    cost: dict[str, Any] | None = None
    margins: dict[str, Any] | None = None
    certified: bool | None = None
    certificate: dict[str, Any] | None = None
    solver: dict[str, Any] | None = None

    def __post_init__(self):
        if self.support not in ("right", "left"):
            raise InvalidInput(f"support must be 'right' or 'left', got {self.support!r}")
        if len(self.joints) != self.trajectory.coefficients.shape[0]:
            raise InvalidInput(
                f"{len(self.joints)} joint names for {self.trajectory.coefficients.shape[0]} trajectories"
            )
        repeated = sorted({j for j in self.joints if list(self.joints).count(j) > 1})
        if repeated:
            raise InvalidInput(f"motion names joint(s) {repeated} more than once")

    def for_robot(self, robot) -> "Motion":
        """The same motion with its joints in `robot.leg_joints` order, mapped by name (docs/DESIGN.md
        decision 9): a name that is no leg joint of the robot, or a leg joint the motion leaves out, is an
        error."""
        from safemotion.trajectory.spline import joint_order

        order = joint_order(self.joints, robot)
        names = list(robot.leg_joints)
        if tuple(self.joints) == tuple(names):
            return self
        traj = JointTrajectory(self.trajectory.coefficients[order], self.duration, self.trajectory.ends)
        return replace(self, joints=tuple(names), trajectory=traj)

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    @property
    def parameters(self) -> np.ndarray:
        """X = (coefficients row-major by joint, T): the vector the symbolic model takes."""
        return np.concatenate([self.trajectory.coefficients.ravel(), [self.duration]])

    @staticmethod
    def from_parameters(x: np.ndarray, n_coefficients: int, ends=AT_REST, **kwargs) -> "Motion":
        x = np.asarray(x, dtype=float)
        n = len(kwargs["joints"])
        if x.shape != (n * n_coefficients + 1,):
            raise InvalidInput(f"X must have {n * n_coefficients + 1} entries, got shape {x.shape}")
        traj = JointTrajectory(x[:-1].reshape(n, n_coefficients), x[-1], ends)
        return Motion(trajectory=traj, **kwargs)

    def boundary(self) -> dict[str, Any]:
        """The state it expects at t = 0 and the one it leaves at t = T: per end, at rest or free, and q
        (rad), q̇ (rad/s), q̈ (rad/s²) by joint — the exact values rounded to the nearest double, so that
        two motions that join exactly record the same numbers (joins are checked exactly by
        `trajectory.chain`) — with the knot spacing h (s) a free end joins on."""
        out = {}
        for side in ("start", "end"):
            state = list(zip(*self.trajectory.exact_end_state(side)))  # (q, q̇, q̈) × joints
            end = self.trajectory.ends[0 if side == "start" else 1]
            out[side] = {
                "ends": end,
                **{k: dict(zip(self.joints, map(float, v))) for k, v in zip(("q", "dq", "ddq"), state)},
                **({"knot_spacing_s": self.trajectory.knot_spacing} if end != REST else {}),
            }
        return out

    def with_(self, **changes) -> "Motion":
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        splines = [
            {"knots": s.t.tolist(), "coefficients": s.c.tolist(), "degree": DEGREE}
            for s in self.trajectory.scipy_splines()
        ]
        return {
            "format": FORMATS["motion"],
            "robot": self.robot,
            "support": self.support,
            "joints": list(self.joints),
            "duration": self.duration,
            "splines": splines,
            "parametrisation": {
                "kind": KINDS[self.trajectory.ends],
                **({} if self.trajectory.ends == AT_REST else {"ends": list(self.trajectory.ends)}),
                "n_coefficients": self.trajectory.coefficients.shape[1],
                "coefficients": self.trajectory.coefficients.tolist(),
            },
            **({} if self.trajectory.ends == AT_REST else {"boundary": self.boundary()}),
            "fixed_joints": dict(self.fixed_joints),
            "task": self.task,
            "cost": self.cost,
            "margins": self.margins,
            "certified": self.certified,
            "certificate": self.certificate,
            "solver": self.solver,
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Motion":
        """A motion from its JSON form. Its portable `splines`, when present, must be exactly the curve of its
        `parametrisation` (compared as exact rational polynomial pieces): a file whose splines say one thing
        and whose parametrisation another is refused, whatever the size of the difference."""
        check_kind(d, "motion", "motion")
        for key in ("robot", "support", "joints", "duration", "parametrisation"):
            if key not in d:
                raise InvalidInput(f"motion file is missing field {key!r}")
        if not isinstance(d["robot"], (str, dict)):
            raise InvalidInput(
                f"motion file: 'robot' must be a bundled robot name or a robot description object, "
                f"got {d['robot']!r}"
            )
        joints = d["joints"]
        if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints):
            raise InvalidInput(f"motion file: 'joints' must be a list of joint names, got {joints!r}")
        traj = _trajectory_of(d)
        fixed = d.get("fixed_joints") or {}
        if not isinstance(fixed, dict) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in fixed.values()
        ):
            raise InvalidInput(
                f"motion file: 'fixed_joints' must map joint names to finite angles (rad), got {fixed!r}"
            )
        for key in ("task", "certificate", "cost", "margins", "solver"):
            if d.get(key) is not None and not isinstance(d[key], dict):
                raise InvalidInput(f"motion file: {key!r} must be an object, got {type(d[key]).__name__}")
        motion = Motion(
            robot=d["robot"],
            support=d["support"],
            joints=tuple(joints),
            trajectory=traj,
            fixed_joints=fixed,
            task=d.get("task") or {},
            cost=d.get("cost"),
            margins=d.get("margins"),
            certified=d.get("certified"),
            certificate=d.get("certificate"),
            solver=d.get("solver"),
        )
        if d.get("splines") is not None:
            check_same_curve(motion, d)
        if "boundary" in d and d["boundary"] != json_round_trip(motion.boundary()):
            raise InvalidInput(
                "motion file: its 'boundary' states are not those of its parametrisation (edited?); refused: "
                "a chain is joined on them"
            )
        return motion

    def save(self, path: str | Path) -> Path:
        """Write the JSON atomically (a temporary file renamed into place)."""
        return write_document(path, "motion", self.to_dict())

    @staticmethod
    def load(path: str | Path) -> "Motion":
        return Motion.from_dict(read_document(path, "motion"))


def _trajectory_of(d: dict) -> JointTrajectory:
    """The `JointTrajectory` of a motion document's `parametrisation` and `duration`, checked."""
    par = d["parametrisation"]
    if not isinstance(par, dict) or "coefficients" not in par:
        raise InvalidInput("motion file: 'parametrisation' must be an object with 'coefficients' (rad)")
    coefficients = numbers(par["coefficients"], "parametrisation.coefficients", ndim=2)
    duration = numbers(d["duration"], "duration", ndim=0)
    ends = par.get("ends", list(AT_REST))  # files before issue 28: at rest at both ends
    try:
        ends = check_ends(ends)
    except InvalidInput as exc:
        raise InvalidInput(f"motion file: parametrisation.{exc}") from None
    traj = JointTrajectory(coefficients, float(duration), ends)
    if traj.duration != float(duration):
        raise InvalidInput(
            f"motion file: duration {float(duration)!r} s is not a duration this parametrisation "
            f"writes (its knots j·T/{traj.basis.n_spans} must be exact doubles; nearest "
            f"{traj.duration!r} s): the file was not written by safemotion or was edited"
        )
    return traj


KINDS = {
    AT_REST: "clamped uniform cubic B-spline, 3 tied control points at each end",
    (
        REST,
        "free",
    ): "uniform cubic B-spline, clamped with 3 tied control points at the start, free at the end",
    (
        "free",
        REST,
    ): "uniform cubic B-spline, free at the start, clamped with 3 tied control points at the end",
    ("free", "free"): "uniform cubic B-spline, free (unclamped) at both ends",
}


def json_round_trip(value):
    """`value` as it reads back from JSON (tuples become lists, floats stay bit for bit)."""
    import json

    return json.loads(json.dumps(value))


def numbers(value, what: str, ndim: int) -> np.ndarray:
    """`value` (from JSON) as a float array of `ndim` dimensions; strings, booleans, ragged rows refused."""
    try:
        raw = np.asarray(value)
    except ValueError:
        raw = None
    if raw is None or raw.dtype.kind not in "iuf" or raw.ndim != ndim:
        shape = "a number" if ndim == 0 else f"a {ndim}-D array of numbers (equal-length rows)"
        raise InvalidInput(f"motion file: {what} must be {shape}, got {str(value)[:80]!r}")
    out = raw.astype(float)
    if not np.all(np.isfinite(out)):
        raise InvalidInput(f"motion file: {what} must be finite, got {str(value)[:80]!r}")
    return out


def check_same_curve(motion: Motion, d: dict) -> None:
    """Refuse a motion file whose portable `splines` are not exactly its parametrisation's curve: the same
    breakpoints and the same polynomial on every piece, in exact rationals (the floats as written)."""
    from safemotion.trajectory.spline import SplineMotion

    portable = SplineMotion.from_dict(
        {"support": d["support"], "joints": d["joints"], "splines": d["splines"], "duration": d["duration"]}
    )
    # The same knot vector and the same coefficients: the same curve (a B-spline's coefficients on given knots
    # are unique). Compared as the doubles written, so exactly; anything else goes to the rational comparison.
    ours = dict(zip(motion.joints, motion.trajectory.scipy_splines()))
    if all(
        s.degree == DEGREE
        and name in ours
        and np.array_equal(s.knots, ours[name].t)
        and np.array_equal(s.coefficients, ours[name].c)
        for name, s in zip(portable.joints, portable.splines)
    ) and set(ours) == set(portable.joints):
        return
    breakpoints, pieces = motion.trajectory.exact_pieces()
    if portable.breakpoints != breakpoints or portable.degree != DEGREE:
        raise InvalidInput(
            "motion file: its portable 'splines' are not the curve of its 'parametrisation' (other "
            f"knots or degree: breakpoints {[float(b) for b in portable.breakpoints][:8]}, expected "
            f"{[float(b) for b in breakpoints][:8]}); refused: which one would be the motion?"
        )
    exact = portable.exact_pieces
    row = {name: j for j, name in enumerate(motion.joints)}
    if set(row) != set(portable.joints):
        raise InvalidInput(
            f"motion file: its portable 'splines' name joints {sorted(portable.joints)}, its "
            f"parametrisation {sorted(row)}"
        )
    for i, (got, want) in enumerate(zip(exact, pieces)):
        for j, name in enumerate(portable.joints):
            if got[j] != want[row[name]]:
                diff = max(abs(float(a - b)) for a, b in zip(got[j], want[row[name]]))
                raise InvalidInput(
                    f"motion file: the portable spline of {name!r} differs from its parametrisation on "
                    f"piece {i} (a polynomial coefficient off by {diff:.3g} rad); refused: which one "
                    "would be the motion?"
                )


def read_motion(path: str | Path):
    """A motion file as a `Motion` (written by safemotion: it has `parametrisation`) or, from its portable
    `splines` field alone, as a `trajectory.spline.SplineMotion` (any planner's B-splines)."""
    from safemotion.trajectory.spline import SplineMotion

    data = read_document(path, "motion")
    return Motion.from_dict(data) if "parametrisation" in data else SplineMotion.from_dict(data)


def rest_motion(robot, support: str, duration: float, n_coefficients: int = 5, posture=None) -> Motion:
    """A motion holding `posture` (rad, default all zeros) still for `duration` s."""
    posture = np.zeros(len(robot.leg_joints)) if posture is None else np.asarray(posture, dtype=float)
    SplineBasis(n_coefficients)
    coeffs = np.repeat(posture[:, None], n_coefficients, axis=1)
    return Motion(
        robot=robot.description,
        support=support,
        joints=tuple(robot.leg_joints),
        trajectory=JointTrajectory(coeffs, duration),
        fixed_joints=dict(robot.fixed_joints),
    )
