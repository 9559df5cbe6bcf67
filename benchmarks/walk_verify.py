"""How fast a whole walk is verified (issue 32): our stop-and-go walk (`safemotion walk
examples/scene_obstacles.json`: 18 steps, 36 phases) whole and its first 16 phases, and — when given
Crocoddyl's output (`benchmarks/compare/crocoddyl_walk.py OUT.json`, in its own environment) — Crocoddyl's
Talos walk (16 phases), its fast verdict and every phase judged. Each verification runs in a fresh
workspace (its interval programs built inside the time; the process's compiled-function caches warm),
median of 3.

    python benchmarks/walk_verify.py [CROCODDYL_OUT.json]   (≈ 1 min; benchmarks/results/walk_verify.md)
"""

from __future__ import annotations

import json
import platform
import sys
import tempfile
from pathlib import Path

from _results import median_time, write_result

from safemotion.certify.schedule import parse_plan
from safemotion.certify.walk import verify_plan
from safemotion.cli.app import main
from safemotion.interop.crocoddyl import from_crocoddyl
from safemotion.interop.ours import from_walk

ROOT = Path(__file__).resolve().parents[1]


def cpu() -> str:
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        return next(line.split(":", 1)[1].strip() for line in lines if line.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or "unknown CPU"


def row(name: str, doc: dict, folder: Path, full: bool = False, safety=None) -> str:
    plan = parse_plan(doc, folder / "walk.json")
    kwargs = {"full": full} if safety is None else {"full": full, "safety": safety}
    seconds, checked = median_time(lambda: verify_plan(plan, **kwargs))
    span = plan.phases[-1].t1 - plan.phases[0].t0
    return (
        f"| {name} | {len(plan.phases)} | {span:.2f} | {checked.status} | {len(checked.results)} | "
        f"{seconds:.2f} |"
    )


def main_() -> None:
    from safemotion.certify.constraints import Safety

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "walk"
        assert (
            main(["walk", str(ROOT / "examples" / "scene_obstacles.json"), "-o", str(out), "--no-report"])
            == 0
        )
        ours = from_walk(json.loads((out / "walk.json").read_text()))
        safety = Safety.from_dict(ours["safety"])
        rows.append(row("ours, whole (library safety)", ours, out, safety=safety))
        first = {**ours, "phases": ours["phases"][:16]}
        rows.append(row("ours, first 16 phases (library safety)", first, out, safety=safety))
    if len(sys.argv) > 1:
        raw_path = Path(sys.argv[1])
        croc = from_crocoddyl(json.loads(raw_path.read_text()))
        rows.append(row("Crocoddyl Talos walk, fast verdict", croc, raw_path.parent))
        rows.append(row("Crocoddyl Talos walk, every phase (--full)", croc, raw_path.parent, full=True))
    table = "\n".join(
        [
            f"# Whole-walk verification ({cpu()}, {platform.machine()}; 2 cores shared with other work)",
            "",
            "| walk | phases | walk (s) | verdict | phases judged | verify (s, median of 3) |",
            "|---|---|---|---|---|---|",
            *rows,
        ]
    )
    print(write_result("walk_verify", table))


if __name__ == "__main__":
    main_()
