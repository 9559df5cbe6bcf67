"""`safemotion demo`: the main job (`safemotion.demo.run`)."""

from __future__ import annotations

import argparse

from safemotion.cli.options import add_no_report, add_output, add_robot, staged_output


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="plan the default certified step (HOAP-3's unless --robot) end to end and write its report",
    )
    add_output(p, "output folder", default="safemotion-demo")
    add_robot(p)
    add_no_report(p)
    p.set_defaults(func=run)


@staged_output()
def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from safemotion import demo

    console = Console(stderr=True)
    with console.status("building the model and compiling it (cached after the first run)") as status:

        def progress(message: str) -> None:
            status.update(message)
            console.log(message)

        return demo.run(args.output, html=not args.no_report, progress=progress, robot=args.robot)
