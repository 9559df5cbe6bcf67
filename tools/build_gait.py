"""Plan HOAP-3's continuous gait (`safemotion.library.gait.build_gait`) into a folder (default:
examples/gait_hoap3): `python tools/build_gait.py [FOLDER]` (≈ 1.5 min on 2 cores). The tests re-prove the
shipped files (tests/test_gait.py); they do not rebuild them."""

from __future__ import annotations

import sys
from pathlib import Path

import safemotion as sm
from safemotion.library.gait import build_gait

if __name__ == "__main__":
    folder = Path(
        sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent.parent / "examples" / "gait_hoap3"
    )
    build_gait(sm.load_robot("hoap3"), folder, progress=lambda line: print(line, flush=True))
    print(f"gait written into {folder}")
