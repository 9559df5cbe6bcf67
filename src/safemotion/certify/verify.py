"""Verify a motion file: the constraints the user asks for (never the ones the file lists), on the robot the
file names, with the verdict and the sealed certificate a reader can keep (`safemotion verify`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from safemotion.certify.binding import required_kinds, seal
from safemotion.certify.certificate import DEFAULT_TIGHTNESS, Certificate, certify, certify_splines
from safemotion.certify.constraints import ALL_KINDS, Safety
from safemotion.errors import SafeMotionError
from safemotion.io import FORMATS, read_document, write_document
from safemotion.robot.load import Robot, robot_from_description
from safemotion.trajectory.motion import Motion, read_motion

EXIT_CODE = {"certified": 0, "violated": 1, "undecided": 4}  # of `safemotion verify` and `kick replan`


def file_robot(
    motion_robot, motion_path: str | Path, fixed_joints=None, robot_file: str | None = None
) -> Robot:
    """The robot a motion file names (its 'robot' field), or the description file `robot_file` instead;
    relative paths are taken against the folder of the file that holds them."""
    if robot_file:
        description = read_document(robot_file, "robot")
        return robot_from_description(description, Path(robot_file).parent, fixed_joints)
    if motion_robot is None:
        raise SafeMotionError("the motion file names no robot: give it a 'robot' field or --robot robot.json")
    return robot_from_description(motion_robot, Path(motion_path).parent, fixed_joints)


def verify_kinds(
    motion, only: str | None = None, contact: str = "cone"
) -> tuple[tuple[str, ...], str | None]:
    """(the kinds to check, why the check is partial or None): by default every kind of the motion's phase
    plus any its task adds (`required_kinds`); `only` ("q,dq,…") or the thesis's contact rows narrow it."""
    full = required_kinds(motion)
    kinds = full
    if contact == "thesis":
        kinds = tuple(k for k in full if k != "cone") + ("zmp", "friction")
    if only is not None:
        asked = tuple(k.strip() for k in only.split(",") if k.strip())
        unknown = sorted(set(asked) - set(ALL_KINDS))
        if not asked or unknown:
            raise SafeMotionError(
                f"--only {only!r}: expected a comma-separated list of {', '.join(ALL_KINDS)}"
            )
        kinds = asked
    missing = [k for k in full if k not in kinds]
    return kinds, (f"only {', '.join(kinds)} checked; not {', '.join(missing)}" if missing else None)


def family_text(task: dict) -> str | None:
    """The `--uncertain` text of the family a motion was planned for (its task's 'uncertainty'), or None."""
    u = task.get("uncertainty")
    if not u:
        return None
    mu = f",mu={u['mu'][0]}..{u['mu'][1]}" if u.get("mu") else ""
    return f"mass={u['mass']},com={u['com_m']}{mu}"


@dataclass
class Verification:
    """A motion file checked: its data as read, the motion, the robot, the kinds checked and the
    certificate."""

    path: Path
    data: dict
    motion: object  # Motion or SplineMotion
    robot: Robot
    kinds: tuple[str, ...]
    partial: str | None
    safety: Safety
    certificate: Certificate
    sensitivity: list[dict] | None = None

    @property
    def exit_code(self) -> int:
        return EXIT_CODE[self.certificate.status]

    def verdict(self) -> str:
        """CERTIFIED / VIOLATED / UNDECIDED, or PARTIAL when fewer kinds than the phase's were checked."""
        cert = self.certificate
        if self.partial and cert.certified:
            return f"PARTIAL — certified for the kinds asked only ({self.partial})"
        return cert.status.upper() + (f" (partial check: {self.partial})" if self.partial else "")

    def table(self, top: int | None = 15) -> list[str]:
        """The constraints' rows, tightest first (`top` of them; None: every one in the file's order)."""
        rows = self.certificate.worst()
        if top is not None:
            rows = sorted(rows, key=lambda r: r["margin_pct"])[:top]
        lines = [f"{'constraint':<24}{'worst margin %':>15}{'upper bound':>14}   where (s)"]
        for r in rows:
            lo, hi = r["argmax"]
            lines.append(
                f"{r['constraint']:<24}{r['margin_pct']:>15.3f}{r['upper']:>14.5g}   [{lo:.5f}, {hi:.5f}]"
            )
        return lines

    def summary(self) -> list[str]:
        """The verdict line, the proven excess (if any) and the family's sensitivities (if any)."""
        cert, st = self.certificate, self.certificate.stats
        shape = (
            "its own B-spline family"
            if isinstance(self.motion, Motion)
            else (f"{st['pieces']} exact spline pieces of degree ≤ {st['degree']}")
        )
        lines = [
            f"\n{len(cert.constraints)} constraints x {cert.upper.shape[1]} intervals ({shape}; kinds "
            f"{', '.join(self.kinds)}; safety {self.safety.to_dict()}): {self.verdict()} ({st['boxes']} "
            f"interval boxes, {st['points']} points, {st['seconds']:.3f} s)"
        ]
        worst = cert.worst_violation() if cert.violated else None
        if worst:
            row, share = worst
            lines.append(
                f"proven excess: {row['constraint']} exceeds its limit by at least {row['lower']:.5g} "
                f"({share * 100:.3g} % of range)"
            )
        if self.sensitivity:
            lines.append(
                f"uncertainty {st['uncertainty']}: what hurts most (first order, at the nominal maximum):"
            )
            lines += [
                f"  {r['constraint']:<22} robust margin {r['robust_margin_pct']:8.3f} %   hurts most: "
                f"{r['parameter']} ({r['effect_pct']:.3f} % of range; all parameters "
                f"{r['all_parameters_pct']:.3f} %)"
                for r in self.sensitivity
            ]
        return lines

    def write(self) -> Path:
        """Embed the certificate, sealed to the content (SHA-256; an untagged file gets its tag first: the
        seal covers it), into the file; a partial check never flags it certified."""
        data = {"format": FORMATS["motion"], **self.data}
        data.update(
            certified=self.certificate.certified and not self.partial,
            certificate=seal(self.robot, data, self.certificate),
        )
        return write_document(self.path, "motion", data)


def verify_file(
    path: str | Path,
    *,
    only: str | None = None,
    contact: str = "cone",
    safety: str | None = None,
    uncertain: str | None = None,
    intervals: int | None = None,
    tightness: float = DEFAULT_TIGHTNESS,
    full: bool = False,
    robot_file: str | None = None,
) -> Verification:
    """Certify the motion file at `path` (safemotion motion or portable splines).

    `safety`: limits shrunk as in `Safety.parse` (None: the motion's own task safety); `uncertain`: a robot
    family as in `Uncertainty.parse` (None: the family the motion was planned for, if any); `intervals`: K
    intervals covering [0, T] (None: the knot spans); `full`: settle every sign even after a violation."""
    data = read_document(path, "motion")
    motion = read_motion(path)
    fixed = getattr(motion, "fixed_joints", None) or data.get("fixed_joints") or None
    robot = file_robot(motion.robot, path, fixed, robot_file)
    task = motion.task or {}
    kinds, partial = verify_kinds(motion, only, contact)
    limits = Safety.parse(safety) if safety is not None else Safety.from_dict(task.get("safety"))
    uncertain = uncertain if uncertain is not None else family_text(task)
    sensitivity = None
    if uncertain:
        from safemotion.certify.uncertainty import Uncertainty, certify_uncertain

        cert, sensitivity = certify_uncertain(
            robot,
            motion,
            Uncertainty.parse(uncertain),
            kinds,
            intervals or 48,
            tightness,
            limits,
            verdict=not full,
        )
    else:
        run = certify if isinstance(motion, Motion) else certify_splines
        cert = run(
            robot,
            motion,
            constraints=kinds,
            intervals=intervals,
            tightness=tightness,
            safety=limits,
            verdict=not full,
        )
    return Verification(Path(path), data, motion, robot, kinds, partial, limits, cert, sensitivity)
