"""`safemotion serve`: the planning service (JSON-RPC 2.0 over ZeroMQ) for one robot."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    from safemotion.cli.options import add_robot

    p = sub.add_parser(
        "serve",
        help="a long-running planning service, JSON-RPC 2.0 over ZeroMQ (methods: ping, verify, kick.replan, "
        "walk.plan, follow.step, plan.step); SIGTERM finishes the request in flight and exits",
    )
    p.add_argument(
        "--bind",
        default="tcp://127.0.0.1:5555",
        help="ZeroMQ endpoint to bind (default %(default)s; tcp://127.0.0.1:0 picks a free port)",
    )
    add_robot(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from safemotion.serve.server import Server
    from safemotion.serve.service import Service

    Server(Service(args.robot or "hoap3"), args.bind).run(signals=True)
    return 0
