"""Build the HOAP-3 step library from scratch with 1 and 2 local workers and through a Dask LocalCluster
(2 workers); print and write a Markdown table (benchmarks/results/library.md). ~5 min per build here.
The compiled model functions are cached on disk: the first build of a machine also pays gcc."""

import sys
import tempfile
import time
from pathlib import Path

import safemotion as sm
from safemotion.library.build import build_library


def main(configs=("local 1", "local 2", "dask 2")) -> None:
    robot = sm.load_robot("hoap3")
    rows = []
    for config in configs:
        kind, n = config.split()
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            if kind == "dask":
                from dask.distributed import Client, LocalCluster

                with (
                    LocalCluster(n_workers=int(n), threads_per_worker=1, dashboard_address=None) as cluster,
                    Client(cluster) as client,
                ):
                    lib = build_library(robot, Path(tmp) / "lib", scheduler=client.scheduler.address)
            else:
                lib = build_library(robot, Path(tmp) / "lib", workers=int(n))
            wall = time.perf_counter() - start
            jobs = lib.index["motions"].values()
            per = [m["seconds"] for m in jobs if m["status"] == "certified"]
            good = sum(1 for s in lib.steps.values() if s["certified"])
            rows.append(
                f"| {config} | {wall:.0f} | {good}/{len(lib.steps)} | "
                f"{sum(1 for m in jobs if m['status'] == 'certified')}/{len(jobs)} | "
                f"{min(per):.1f}–{max(per):.1f} |"
            )
            print(rows[-1], flush=True)
    table = "\n".join(
        [
            "| executor | wall (s) | steps certified | motions certified | s per motion |",
            "|---|---|---|---|---|",
            *rows,
        ]
    )
    out = Path(__file__).parent / "results" / "library.md"
    out.write_text("# Step library build (HOAP-3, 24 steps: 24 swings + 8 transfers)\n\n" + table + "\n")
    print(table)


if __name__ == "__main__":
    main(tuple(sys.argv[1:]) or ("local 1", "local 2", "dask 2"))
