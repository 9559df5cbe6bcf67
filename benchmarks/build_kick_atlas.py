"""Build the default HOAP-3 kick atlas shipped in the package (src/safemotion/data/kick_atlas_hoap3.json)
on the library's parallel machinery, timing 1 and 2 workers when asked.

    python benchmarks/build_kick_atlas.py [OUT_FOLDER] [--workers N]

Boxes at `ATLAS_POSITIONS`. Same as `safemotion kick box --atlas -o OUT_FOLDER [--workers N] [--install]`
(resumable: an interrupted build is finished by running it again).
"""

import argparse
import time

from safemotion.library.atlas import build_atlas_parallel
from safemotion.replan.kick import ATLAS_POSITIONS
from safemotion.robot.load import load_robot

if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("out", nargs="?", default="kick-atlas-build")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    start = time.perf_counter()
    atlas, failed = build_atlas_parallel(load_robot("hoap3"), args.out, ATLAS_POSITIONS, workers=args.workers,
                                         progress=lambda e: print(f"{e['done']}/{e['total']} {e['job']}: "
                                                                  f"{e['status']} ({e['seconds']:.1f} s)", flush=True))
    print(f"{len(atlas.entries)} boxes ({len(failed)} failed) in {time.perf_counter() - start:.0f} s with "
          f"{args.workers or 'all'} workers → {args.out}/kick_atlas.json")
