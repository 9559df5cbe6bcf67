"""`safemotion verify`: certify a motion file for the constraints the user asks."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    from safemotion.certify.certificate import DEFAULT_TIGHTNESS
    from safemotion.certify.constraints import MAX_INTERVALS
    from safemotion.cli.options import finite_float, int_range

    p = sub.add_parser(
        "verify",
        help="certify a motion file: exit 0 certified, 1 violation proven, 4 undecided "
        "(by default every constraint of the motion's phase, whatever the file says)",
    )
    p.add_argument(
        "motion",
        nargs="+",
        help="motion JSON file (format safemotion.motion/1); several: a chain, its joins checked exactly "
        "(the same q, q̇, q̈) before each file is certified; or one walk of any planner (safemotion.plan/1: "
        "a contact schedule and each phase's splines) or of ours (safemotion.walk/1): every phase, join and "
        "contact change",
    )
    p.add_argument(
        "--intervals",
        type=int_range(1, MAX_INTERVALS),
        default=None,
        help=f"cover [0, T] by K intervals, 1 … {MAX_INTERVALS} (default: knot spans)",
    )
    p.add_argument(
        "--tightness",
        type=finite_float(1e-9, 1.0, open_low=True),
        default=DEFAULT_TIGHTNESS,
        help="bisect until within this fraction of each range, in (0, 1] (default %(default)s)",
    )
    p.add_argument(
        "--top",
        type=int_range(1, 1_000_000),
        default=15,
        help="rows to show, tightest first (default %(default)s)",
    )
    p.add_argument("--all", action="store_true", help="show every constraint")
    add_check_options(p)
    add_walk_options(p)
    p.set_defaults(func=run)


def add_walk_options(p) -> None:
    """A walk's (safemotion.plan/1) tolerances and its JSON report."""
    from safemotion.certify.walk import ANGLE_TOLERANCE_RAD, CONTACT_TOLERANCE_M, JOIN_TOLERANCE
    from safemotion.cli.options import finite_float

    p.add_argument(
        "--join-tolerance",
        type=finite_float(0.0, 1.0),
        default=JOIN_TOLERANCE,
        help="walk: q, q̇, q̈ may differ by this much (rad, rad/s, rad/s²) where phases join "
        "(default %(default)s)",
    )
    p.add_argument(
        "--contact-tolerance",
        type=finite_float(0.0, 0.1),
        default=CONTACT_TOLERANCE_M,
        help="walk: a landing sole within this distance (m) of its scheduled pose, a stance sole's drift "
        f"(default %(default)s; orientation {ANGLE_TOLERANCE_RAD} rad)",
    )
    p.add_argument("--json", action="store_true", help="walk: print the report as JSON instead of text")


def add_check_options(p) -> None:
    """What is checked: --full, --write, --safety, --uncertain, --robot, --contact, --only."""
    from safemotion.cli.options import add_contact, add_robot_file

    p.add_argument(
        "--full",
        action="store_true",
        help="settle every constraint's sign even after a violation is proven (slower on violated motions; "
        "a walk: judge every phase, not only those up to the first violated one)",
    )
    p.add_argument("--write", action="store_true", help="embed the certificate into the motion file")
    p.add_argument(
        "--safety",
        "--margin",
        dest="safety",
        default=None,
        help="certify against limits shrunk by e.g. 'tau=10%%,dq=5%%,cop=5mm,mu=90%%' "
        "(default: the motion's own task safety, a walk's 'safety' field; 'none' for the bare limits)",
    )
    p.add_argument(
        "--uncertain",
        default=None,
        help="certify for every robot in e.g. 'mass=5%%,com=5mm,mu=0.4..0.6' (each body's mass and "
        "CoM; the friction range)",
    )
    add_robot_file(p)
    add_contact(
        p,
        "contact model to certify: cone (default: the sole's full contact wrench cone) or thesis "
        "(ZMP + friction, no yaw moment: a partial check, labelled so)",
    )
    p.add_argument(
        "--only",
        default=None,
        metavar="KINDS",
        help="check only these constraint kinds (comma-separated, e.g. q,dq,tau): a partial check, "
        "labelled PARTIAL, never CERTIFIED",
    )


def run_walk(args: argparse.Namespace) -> int:
    """`safemotion verify WALK.json` for a safemotion.plan/1 document."""
    import json

    from safemotion.certify.constraints import Safety
    from safemotion.certify.schedule import parse_plan
    from safemotion.certify.walk import report_lines, verify_plan
    from safemotion.errors import InvalidInput
    from safemotion.io import FORMATS, read_document

    ignored = [
        o
        for o, v in (
            ("--only", args.only),
            ("--uncertain", args.uncertain),
            ("--write", args.write),
            ("--intervals", args.intervals),
        )
        if v
    ]
    if ignored or args.contact != "cone":
        raise InvalidInput(
            f"{', '.join(ignored or ['--contact'])}: not for a walk document (safemotion.plan/1); it is "
            "checked whole, for the contact wrench cone, and is not written"
        )
    path = args.motion[0]
    data = read_document(path, ("plan", "walk"))
    if data.get("format") == FORMATS["walk"]:  # ours: its embedded motions verified whole, not by library
        from safemotion.interop.ours import from_walk

        data = from_walk(data)
    plan = parse_plan(data, path, args.robot)
    checked = verify_plan(
        plan,
        safety=Safety.parse(args.safety) if args.safety is not None else Safety.from_dict(data.get("safety")),
        tightness=args.tightness,
        full=args.full,
        join_tolerance=args.join_tolerance,
        contact_tolerance=args.contact_tolerance,
    )
    print(json.dumps(checked.to_dict(), indent=1) if args.json else "\n".join(report_lines(checked)))
    return checked.exit_code


def is_walk(path: str) -> bool:
    """A safemotion.plan/1 or safemotion.walk/1 document (read once more by `run_walk`)."""
    from safemotion.io import FORMATS, read_document

    try:
        fmt = read_document(path, ("plan", "walk", "motion")).get("format")
    except Exception:  # the motion reader reports it
        return False
    return fmt in (FORMATS["plan"], FORMATS["walk"])


def run(args: argparse.Namespace) -> int:
    from safemotion.certify.verify import verify_file
    from safemotion.trajectory.chain import check_chain_files

    if len(args.motion) == 1 and is_walk(args.motion[0]):
        return run_walk(args)

    if len(args.motion) > 1:
        check_chain_files(args.motion)
        print(f"chain of {len(args.motion)} motions: every join exact (the same q, q̇ and q̈)")
    codes = []
    for path in args.motion:
        checked = verify_file(
            path,
            only=args.only,
            contact=args.contact,
            safety=args.safety,
            uncertain=args.uncertain,
            intervals=args.intervals,
            tightness=args.tightness,
            full=args.full,
            robot_file=args.robot,
        )
        if len(args.motion) > 1:
            print(f"\n{path}")
        print("\n".join(checked.table(None if args.all else args.top) + checked.summary()))
        if args.write:
            checked.write()
            print(f"certificate written into {path} (bound to its content by SHA-256)")
        codes.append(checked.exit_code)
    return next((c for c in (1, 4) if c in codes), max(codes))  # a proven violation first, then undecided
