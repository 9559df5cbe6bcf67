"""The options several commands share, declared once with their validators; defaults come from the
library's constants and are shown in the help."""

from __future__ import annotations

import argparse
import functools
import math
from typing import Callable

from safemotion.output import check_output, staged

CONTACT_HELP = (
    "contact model: cone (default: the sole's full contact wrench cone) or thesis (ZMP in the sole "
    "+ F_x²+F_y² ≤ μ²F_z², no yaw moment)"
)


def finite_float(lo: float, hi: float, open_low: bool = False) -> Callable[[str], float]:
    """argparse type: a finite number in [lo, hi] (or (lo, hi] with `open_low`); NaN, ∞ and others refused."""

    def number(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (math.isfinite(value) and lo <= value <= hi) or (open_low and value == lo):
            raise argparse.ArgumentTypeError(
                f"expected a finite number in {'(' if open_low else '['}{lo:g}, {hi:g}], got {text!r}"
            )
        return value

    return number


def int_range(lo: int, hi: int) -> Callable[[str], int]:
    """argparse type: an integer in [lo, hi]."""

    def integer(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo}, {hi}], got {text!r}")
        return value

    return integer


def staged_output(resumable: Callable[[argparse.Namespace], bool] = lambda args: False):
    """Decorator of a command's `run`: it writes into a staging folder moved onto `-o` only when it succeeds
    (`safemotion.output`); a resumable build (`resumable(args)`) writes in place, its -o checked first."""

    def wrap(func):
        @functools.wraps(func)
        def run(args: argparse.Namespace) -> int:
            if resumable(args):
                check_output(args.output)
                return func(args)
            with staged(args.output) as out:
                return func(argparse.Namespace(**{**vars(args), "output": str(out)}))

        return run

    return wrap


def add_output(p: argparse.ArgumentParser, what: str = "output folder", default: str | None = None) -> None:
    """-o/--output: the folder written (all at once, when the command succeeds)."""
    if default is None:
        p.add_argument("-o", "--output", required=True, help=what)
    else:
        p.add_argument("-o", "--output", default=default, help=f"{what} (default ./{default})")


def add_no_report(p: argparse.ArgumentParser, what: str = "report.html and motion.gif") -> None:
    p.add_argument("--no-report", action="store_true", help=f"skip {what}")


def add_robot(p: argparse.ArgumentParser) -> None:
    """--robot: a bundled robot by name."""
    from safemotion.robot.registry import DEFAULT as DEFAULT_ROBOT

    p.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        help="bundled robot by name, or a robot description file ROBOT.json (safemotion.robot/1; "
        "default %(default)s)",
    )


def add_robot_file(p: argparse.ArgumentParser) -> None:
    """--robot: a robot description file instead of the one a motion file names."""
    p.add_argument(
        "--robot",
        default=None,
        help='robot description JSON ({"urdf": …, "leg_joints": […], "soles": {…}, …}) instead of '
        "the file's own 'robot'",
    )


def add_safety(p: argparse.ArgumentParser, help_text: str | None = None) -> None:
    """--safety: the limits kept free for the controller (default: the library's DEFAULT_SAFETY)."""
    from safemotion.certify.constraints import DEFAULT_SAFETY

    text = DEFAULT_SAFETY.to_text()
    p.add_argument(
        "--safety",
        default=text,
        help=(
            help_text
            or "limits kept free for the controller, e.g. "
            "'tau=10%%,dq=5%%,cop=5mm' ('none' for the bare limits)"
        )
        + f" (default {text.replace('%', '%%')})",
    )


def add_contact(p: argparse.ArgumentParser, help_text: str = CONTACT_HELP) -> None:
    p.add_argument("--contact", choices=["cone", "thesis"], default="cone", help=help_text)


def add_library(p: argparse.ArgumentParser) -> None:
    """--library, or --robot: the library shipped for a bundled robot."""
    from safemotion.robot.registry import DEFAULT as DEFAULT_ROBOT

    p.add_argument("--library", default=None, help="library folder (default: the one shipped for --robot)")
    p.add_argument(
        "--robot", default=None, help=f"bundled robot whose shipped library to use (default {DEFAULT_ROBOT})"
    )


def library_of(args: argparse.Namespace):
    """The library folder the command line names: --library, else the one shipped for --robot (or the default
    robot); a robot without a shipped library is an error saying how to build one."""
    from safemotion.errors import InvalidInput
    from safemotion.robot import registry

    if args.library is not None:
        if args.robot is not None:
            raise InvalidInput("give --library or --robot, not both: a library names its own robot")
        return args.library
    if args.robot is not None and args.robot not in registry.REGISTRY:
        raise InvalidInput(
            f"--robot {args.robot!r}: only a bundled robot ({', '.join(registry.REGISTRY)}) ships a library; "
            f"build one with `safemotion library build --robot {args.robot} -o FOLDER`, pass --library FOLDER"
        )
    spec = registry.bundled(args.robot) if args.robot else registry.default()
    folder = spec.step_library
    if folder is None or not folder.is_dir():
        raise InvalidInput(
            f"no step library is shipped for {spec.name!r}: build one with "
            f"`safemotion library build --robot {spec.name} -o FOLDER` and pass --library FOLDER"
        )
    return folder


def add_parallel(p: argparse.ArgumentParser, prefix: str = "") -> None:
    """--workers and --scheduler of the parallel builds (library, atlas)."""
    p.add_argument(
        "--workers",
        type=int_range(1, 1024),
        default=None,
        help=f"{prefix}local processes (default: the machine's cores)",
    )
    p.add_argument(
        "--scheduler", default=None, help=f"{prefix}Dask scheduler address (e.g. tcp://host:8786): run there"
    )


KICK_FLAG_LIMIT_CM = 1000.0  # parse time: |x|, h ≤ 10 m (no robot's); its own ranges once it is known


def add_kick_position(p: argparse.ArgumentParser, required: bool = False, prefix: str = "") -> None:
    """--x-cm, --h-cm: the ball ahead of the support toe and the impact height on it (cm). Defaults and
    ranges are the robot's (`tasks.kick.kick_scale`: HOAP-3's × its leg ratio), known once the robot is:
    parsed here as finite numbers (h > 0), then `kick_position` fills in the defaults, checks the ranges."""
    from safemotion.tasks.kick import BALL_DIAMETER, KICK_DEFAULT_H_M, KICK_DEFAULT_X_M, KICK_X_RANGE_M

    x0, x1 = (v * 100 for v in KICK_X_RANGE_M)
    limit = KICK_FLAG_LIMIT_CM
    default = "" if required else "default {:g}, "
    scaled = "another robot: × its leg ratio, e.g. ×2.757 on g1"  # tests/test_kick_g1.py checks the ratio
    p.add_argument(
        "--x-cm",
        type=finite_float(-limit, limit),
        default=None,
        required=required,
        help=f"{prefix}ball this far ahead of the support toe (cm; HOAP-3: "
        + default.format(KICK_DEFAULT_X_M * 100)
        + f"{x0:g} … {x1:g}; {scaled})",
    )
    p.add_argument(
        "--h-cm",
        type=finite_float(0.0, limit, open_low=True),
        default=None,
        required=required,
        help=f"{prefix}impact height on the ball (cm; HOAP-3: "
        + default.format(KICK_DEFAULT_H_M * 100)
        + f"in (0, {BALL_DIAMETER * 100:g}) on its {BALL_DIAMETER * 100:g} cm ball; {scaled})",
    )


def kick_position(args: argparse.Namespace, robot) -> tuple[float, float]:
    """(x, h) in m of --x-cm/--h-cm for `robot`: as given, else its defaults (`tasks.kick.kick_scale`);
    outside its ranges an `InvalidInput` naming the flag, the robot and its ranges (exit 3)."""
    from safemotion.tasks.kick import kick_scale

    scale = kick_scale(robot)
    x = scale.x if args.x_cm is None else args.x_cm / 100
    h = scale.h if args.h_cm is None else args.h_cm / 100
    scale.check(x, h, names=("--x-cm", "--h-cm"))
    return x, h


def kick_lines(robot, x: float, h: float) -> list[str]:
    """What the kick of `robot` is (its scale, `tasks.kick.kick_scale`), for the commands to print."""
    from safemotion.tasks.kick import kick_scale

    s = kick_scale(robot)
    return [
        f"kick          {robot.name}: ball of {s.ball_diameter * 100:.4g} cm at x = {x * 100:.4g} cm, hit at "
        f"h = {h * 100:.4g} cm, {s.speed:.4g} m/s forward (HOAP-3's × leg ratio {s.leg:g}, speed × "
        f"√{s.leg:g})"
    ]


def add_coefficients(p: argparse.ArgumentParser) -> None:
    from safemotion.trajectory.bspline import DEFAULT_COEFFICIENTS, MAX_COEFFICIENTS, MIN_COEFFICIENTS

    p.add_argument(
        "--coefficients",
        type=int_range(MIN_COEFFICIENTS, MAX_COEFFICIENTS),
        default=DEFAULT_COEFFICIENTS,
        help=f"B-spline coefficients per joint, Ns = {MIN_COEFFICIENTS} … {MAX_COEFFICIENTS} (default "
        f"%(default)s: Ns + 1 knot spans)",
    )


def add_duration(p: argparse.ArgumentParser, example: str = "") -> None:
    p.add_argument(
        "--duration-s",
        type=finite_float(0.0, 60.0, open_low=True),
        default=None,
        help=f"fix T (s, in (0, 60]){example} instead of optimising it",
    )
