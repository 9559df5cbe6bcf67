"""Build the kick atlas shipped in the package for a robot (src/safemotion/data/kick_atlas_<robot>.json)
on the library's parallel machinery: boxes at its layout's positions, then at the holes of the coverage
map of its rectangle until none is left (`replan.kick.atlas_layout`: HOAP-3's `ATLAS_POSITIONS` and
`COVERAGE_RECTANGLE`; the G1's from its registry entry).

    python benchmarks/build_kick_atlas.py [OUT_FOLDER] [--robot hoap3|g1] [--workers N]

Same as `safemotion kick box --robot R --atlas -o OUT_FOLDER [--workers N] [--install]` (resumable: an
interrupted build is finished by running it again). Prints the wall time and the sum of the jobs' own times
(what one worker would take).
"""

import argparse
import json
import time
from pathlib import Path

from safemotion.library.atlas import build_covering_atlas
from safemotion.robot.load import load_robot

if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("out", nargs="?", default="kick-atlas-build")
    parser.add_argument("--robot", default="hoap3")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    start = time.perf_counter()
    atlas, failed = build_covering_atlas(
        load_robot(args.robot),
        args.out,
        workers=args.workers,
        progress=lambda e: print(
            f"{e['done']}/{e['total']} {e['job']}: {e['status']} ({e['seconds']:.1f} s)", flush=True
        ),
        on_round=lambda r, c: print(f"round {r}: {c.summary()}", flush=True),
    )
    jobs = sum(json.loads(f.read_text())["seconds"] for f in (Path(args.out) / "boxes").glob("*.json"))
    print(
        f"{len(atlas.entries)} boxes ({len(failed)} failed) in {time.perf_counter() - start:.0f} s with "
        f"{args.workers or 'all'} workers (jobs' own times: {jobs:.0f} s) → {args.out}/kick_atlas.json"
    )
