"""Build the default HOAP-3 kick atlas shipped in the package (src/safemotion/data/kick_atlas_hoap3.json).

    python benchmarks/build_kick_atlas.py [OUT.json]

Boxes at `ATLAS_POSITIONS`. Same as `safemotion kick box --atlas --install -o OUT`.
"""

import sys
import time

from safemotion.replan.kick import ATLAS_POSITIONS, build_atlas, default_atlas_path
from safemotion.robot.load import load_robot

if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else default_atlas_path()
    start = time.perf_counter()
    atlas = build_atlas(load_robot("hoap3"), ATLAS_POSITIONS, progress=lambda m: print(m, flush=True))
    atlas.save(out)
    print(f"{len(atlas.entries)} boxes in {time.perf_counter() - start:.0f} s → {out}")
