"""Behaviour before and after a refactor: run the README's commands and the examples, \
record every exit code and
a digest of every file they write (JSON canonicalised with wall-clock fields dropped), then compare two
records.

    python tools/behaviour_check.py run OUT.json [--work DIR]    # with the safemotion on sys.path
    python tools/behaviour_check.py compare BEFORE.json AFTER.json

JSON files are compared after dropping the keys in `VOLATILE` (times measured, and the binding digest, which
covers the certificate's measured `seconds`) with the work folder's path replaced: every other field — the
parametrisation, the splines, every bound of every certificate — must be equal to the bit; Markdown without
its lines of times; PNG/HTML/GIF are not compared (renderer versions, timestamps), only that they were
written.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import subprocess
import sys
import time
from pathlib import Path

# wall-clock measurements, and the binding digest (it covers the certificate's own `seconds`)
VOLATILE = {"seconds", "cpu_s", "evaluations_s", "solver_s", "certification_s", "decision_ms", "binding"}
VOLATILE_LINE = re.compile(r"^time  |\d ms\b|[\d.]+ s wall")
ROOT = Path(__file__).resolve().parents[1]


def commands(work: Path) -> list[tuple[str, list[str]]]:
    """(name, argv after `safemotion`) in order; later ones read what earlier ones wrote."""
    w = str(work)
    return [
        ("demo", ["demo", "-o", f"{w}/demo"]),
        ("verify", ["verify", f"{w}/demo/motion.json"]),
        ("verify-only-q", ["verify", f"{w}/demo/motion.json", "--only", "q"]),
        ("verify-thesis", ["verify", f"{w}/demo/motion.json", "--contact", "thesis"]),
        ("verify-write", ["verify", f"{w}/demo/motion.json", "--write", "-o", f"{w}/verified"]),
        ("plan-hybrid", ["plan", "step", "--method", "hybrid", "-o", f"{w}/hybrid", "--no-report"]),
        ("plan-grid", ["plan", "step", "--method", "grid", "-o", f"{w}/grid", "--no-report"]),
        ("plan-energy", ["plan", "step", "--cost", "energy", "-o", f"{w}/energy", "--no-report"]),
        ("kick-plan", ["kick", "plan", "-o", f"{w}/kick", "--no-report"]),
        ("kick-replan", ["kick", "replan", "--x-cm", "3", "--h-cm", "3", "-o", f"{w}/replan"]),
        ("kick-replan-outside", ["kick", "replan", "--x-cm", "30", "--h-cm", "3", "-o", f"{w}/replan-out"]),
        ("library-list", ["library", "list"]),
        ("library-show", ["library", "show", "R1-L1", "-o", f"{w}/show"]),
        ("walk", ["walk", "examples/scene_obstacles.json", "-o", f"{w}/walk"]),
        (
            "walk-mha",
            [
                "walk",
                "examples/scene_obstacles.json",
                "--method",
                "mha",
                "-o",
                f"{w}/walk-mha",
                "--no-report",
            ],
        ),
        ("simulate-walk", ["simulate", f"{w}/walk/walk.json", "-o", f"{w}/walk/physics"]),
        ("follow", ["follow", "examples/scene_follow.json", "-o", f"{w}/follow"]),
        ("follow-plain", ["follow", "examples/scene_cluttered.json", "--plain", "-o", f"{w}/plain"]),
        ("report", ["report", f"{w}/demo/motion.json", "-o", f"{w}/report"]),
        ("wrong-kind-walk", ["walk", f"{w}/demo/motion.json", "-o", f"{w}/wrong1"]),
        ("wrong-kind-verify", ["verify", "examples/scene_obstacles.json"]),
        ("missing-file", ["verify", f"{w}/nothing.json"]),
        ("model", ["model"]),
    ]


PACKAGE_PATH = re.compile(r"\S*/src/safemotion/")  # the package's own files, wherever the checkout is


def _clean(x, work: str):
    if isinstance(x, dict):
        return {k: _clean(v, work) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [_clean(v, work) for v in x]
    if isinstance(x, str):
        return PACKAGE_PATH.sub("<package>/", x.replace(work, "<work>"))
    return x


def digest(path: Path, work: Path) -> str:
    """SHA-256 of the file's content without what a clock measured (JSON: the VOLATILE keys; Markdown: the
    lines with a time); "written" for images and pages."""
    data = path.read_bytes()
    if path.suffix == ".json":
        doc = _clean(json.loads(data), str(work))
        untagged = {k: v for k, v in doc.items() if k != "format"} if isinstance(doc, dict) else doc
        return (
            hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
            + " "
            + hashlib.sha256(json.dumps(untagged, sort_keys=True).encode()).hexdigest()
        )
    elif path.suffix == ".md":
        data = "\n".join(ln for ln in data.decode().splitlines() if not VOLATILE_LINE.search(ln)).encode()
    else:
        return "written"
    return hashlib.sha256(data).hexdigest()


def run(out: Path, work: Path) -> None:
    work.mkdir(parents=True, exist_ok=True)
    record = {}
    for name, argv in commands(work):
        t = time.perf_counter()
        p = subprocess.run(
            [sys.executable, "-m", "safemotion.cli", *argv], cwd=ROOT, capture_output=True, text=True
        )
        record[name] = {
            "exit": p.returncode,
            "stderr_last": (p.stderr.strip().splitlines() or [""])[-1].replace(str(work), "<work>"),
        }
        print(f"{name:22s} exit {p.returncode}  {time.perf_counter() - t:6.1f} s", flush=True)
    out.write_text(json.dumps({"commands": record, "files": digests(work)}, indent=1, sort_keys=True))


def digests(work: Path) -> dict[str, str]:
    return {str(f.relative_to(work)): digest(f, work) for f in sorted(work.rglob("*")) if f.is_file()}


def compare(a: Path, b: Path) -> int:
    ra, rb = json.loads(a.read_text()), json.loads(b.read_text())
    bad = 0
    for name in sorted(set(ra["commands"]) | set(rb["commands"])):
        ea, eb = ra["commands"].get(name, {}).get("exit"), rb["commands"].get(name, {}).get("exit")
        if ea != eb:
            bad += 1
            print(f"exit code differs: {name}: {ea} -> {eb}")
    tagged = 0
    for f in sorted(set(ra["files"]) | set(rb["files"])):
        da, db = ra["files"].get(f), rb["files"].get(f)
        if da != db and da and db and da.split()[-1] == db.split()[-1]:
            tagged += 1  # the same document, now with its `format` tag
            print(f"tag added:    {f}")
        elif da != db:
            bad += 1
            print(f"file differs: {f}: {str(da)[:12]} -> {str(db)[:12]}")
    n = len(ra["files"])
    print(
        f"{len(ra['commands'])} commands, {n} files compared: {bad} differences ({tagged} files only gained "
        "their format tag)"
    )
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    r.add_argument("--work", type=Path, default=Path("/tmp/behaviour-work"))
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    d = sub.add_parser("redigest", help="recompute a record's file digests from its work folder")
    d.add_argument("record", type=Path)
    d.add_argument("work", type=Path)
    args = ap.parse_args()
    if args.what == "redigest":
        record = json.loads(args.record.read_text())
        record["files"] = digests(args.work)
        args.record.write_text(json.dumps(record, indent=1, sort_keys=True))
        return 0
    if args.what == "run":
        run(args.out, args.work)
        return 0
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
