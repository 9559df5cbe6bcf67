"""Speed per bundled robot (issue 27): the first run on a fresh machine (its model compiled into an empty
cache), certifying one swing of its shipped library, planning one minimum-time step by exchange.

    python benchmarks/bench_robots.py [ROBOT ...]      (default hoap3 g1 talos; ≈ 2 min a robot)

First run: `safemotion plan step --robot NAME --no-report` in a new process with SAFEMOTION_CACHE an empty
folder (what a new user's first command costs: import, compiling the model's functions, planning). The
other rows run in this process with the cache warm, each the median of 3 (wall clock; the exchange row
also its iterations per round, the CPU time of a plan and the load average, the machine being shared).
Library build time: what `library build` recorded in the shipped index (its machine, its workers). Writes
benchmarks/results/robots.md.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import median_time


def cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def first_run(name: str) -> tuple[float, int]:
    """(seconds, exit code) of the first `plan step` on an empty cache."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, SAFEMOTION_CACHE=cache)
        cmd = [sys.executable, "-m", "safemotion", "plan", "step", "--robot", name, "-o", out, "--no-report"]
        t = time.perf_counter()
        rc = subprocess.run(cmd, env=env, capture_output=True, text=True).returncode
        return time.perf_counter() - t, rc


def rows(name: str) -> list[str]:
    import safemotion as sm
    from safemotion.certify.constraints import DEFAULT_SAFETY, Safety
    from safemotion.library.store import Library
    from safemotion.plan.methods import plan
    from safemotion.plan.problem import Problem
    from safemotion.robot.registry import bundled
    from safemotion.robot.workspace import Workspace
    from safemotion.tasks.step import step_task

    out = []
    seconds, rc = first_run(name)
    out.append(
        f"| {name} | first run, empty cache (`plan step`, compiles its model) | {seconds:.0f} s | exit {rc} |"
    )
    print(out[-1], flush=True)
    robot = sm.load_robot(name)
    folder = bundled(name).step_library
    if folder is not None and folder.is_dir():
        lib = Library.load(folder, robot)
        motion = lib.motion("R1-L1", "swing")
        ws = Workspace(robot)

        def certify():
            return sm.certify(
                robot,
                motion,
                constraints=tuple(motion.task["continuous"]),
                safety=Safety.from_dict(motion.task["safety"]),
                workspace=ws,
            )

        certify()  # warm-up: its evaluators built
        s, cert = median_time(certify)
        out.append(
            f"| {name} | certify one swing (R1-L1 of its library) | {s * 1000:.0f} ms | certified "
            f"{cert.certified}, {len(cert.constraints)} rows × {cert.upper.shape[1]} intervals |"
        )
        print(out[-1], flush=True)
        build = lib.index.get("build") or {}
        if build.get("seconds"):
            out.append(
                f"| {name} | build its 24-step library (`library build`, as recorded in its index) | "
                f"{build['seconds'] / 60:.1f} min | {build.get('workers')} workers |"
            )
            print(out[-1], flush=True)
    step = Problem.build(robot, step_task(robot, cost="duration", contact="cone", safety=DEFAULT_SAFETY))
    plan(step, "exchange")  # warm-up: the compiled functions loaded
    cpu = time.process_time()
    s, result = median_time(lambda: plan(step, "exchange"))
    cpu = (time.process_time() - cpu) / 3
    per_round = "+".join(str(r["iterations"]) for r in result.rounds)
    out.append(
        f"| {name} | plan one minimum-time step by exchange, cold start (no warm motion) | {s:.2f} s | "
        f"{result.iterations} iterations ({per_round}), {len(result.rounds)} rounds, certified "
        f"{result.certified}, T = {result.motion.duration:.3f} s; CPU {cpu:.2f} s a plan (mean of 3), "
        f"load average {os.getloadavg()[0]:.1f} |"
    )
    print(out[-1], flush=True)
    return out


def main() -> None:
    sys.path.insert(0, os.path.dirname(__file__))
    from _results import write_result

    names = sys.argv[1:] or ["hoap3", "g1", "talos"]
    table = [
        f"CPU: {cpu_model()}, {os.cpu_count()} cores (shared: load average {os.getloadavg()[0]:.1f} at the "
        "start); wall clock; warm rows: median of 3.",
        "",
        "| robot | case | time | detail |",
        "|---|---|---|---|",
    ]
    for name in names:
        table += rows(name)
    print(write_result("robots", "\n".join(table)))


if __name__ == "__main__":
    main()
