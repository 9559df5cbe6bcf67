"""The planning service under load (issue 29): `safemotion serve` in its own process, 4 clients on
localhost sending a mix of requests (ping, kick.replan, verify of the demo step's swing, walk.plan of a
~30-step scene among 10 obstacles by SMHA*, follow.step), end to end at the client.

    python benchmarks/bench_serve.py [N]      (N requests in all, default 10 000; ≈ 3 min; writes
                                              benchmarks/results/serve.md)

Reports per method p50 / p99 latency (ms, wall, at the client): of one client alone (200 requests each,
verify 50), and under the load of the 4 (queueing behind the others included); errors on good requests
(must be 0), and the server's resident memory (VmRSS) after a warm-up and at the end."""

from __future__ import annotations

import json
import os
import platform
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from _results import write_result
from bench_navigate import random_scene

from safemotion.robot.registry import bundled
from safemotion.serve.client import Client

CLIENTS = 4
MIX = (("ping", 3), ("kick.replan", 3), ("follow.step", 2), ("walk.plan", 1), ("verify", 1))


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def requests() -> dict[str, dict]:
    scene = {**random_scene(np.random.default_rng(3), 10, 0), "robot": "hoap3"}
    swing = json.loads((bundled("hoap3").step_library / "motions" / "swing_L1-R1.json").read_text())
    return {
        "ping": {},
        "kick.replan": {"x_cm": 1.0, "h_cm": 3.0},
        "follow.step": {"scene": scene, "pose": [0.0, 0.0, 0.0], "posture": "L4", "target": [1.5, 0.3]},
        "walk.plan": {"scene": scene, "method": "mha"},
        "verify": {"motion": swing},
    }


def start_server() -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "safemotion", "serve", "--bind", address],
        stderr=subprocess.DEVNULL,
        env=dict(os.environ),
    )
    with Client(address, timeout_s=300) as c:
        c.call("ping")  # up: its robot, library and atlas loaded
    return proc, address


def run_client(address: str, order: list[str], params: dict, times: dict, errors: list) -> None:
    with Client(address, timeout_s=300) as c:
        for method in order:
            t = time.perf_counter()
            try:
                c.call(method, **params[method])
            except Exception as exc:  # noqa: BLE001 — counted
                errors.append(f"{method}: {exc}")
            times[method].append(time.perf_counter() - t)


def alone(address: str, params: dict, repeat: int = 200) -> dict[str, np.ndarray]:
    """Per method, the latency (ms) of `repeat` requests from one client alone (verify: a quarter)."""
    out = {}
    with Client(address, timeout_s=300) as c:
        for method, p in params.items():
            ms = []
            for _ in range(repeat // 4 if method == "verify" else repeat):
                t = time.perf_counter()
                c.call(method, **p)
                ms.append((time.perf_counter() - t) * 1000)
            out[method] = np.array(ms)
    return out


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    params = requests()
    proc, address = start_server()
    try:
        with Client(address, timeout_s=300) as c:  # warm-up: every method once, twice
            for method in params:
                for _ in range(2):
                    c.call(method, **params[method])
        single = alone(address, params)
        rss0 = rss_mb(proc.pid)
        weights = [w for _, w in MIX]
        rng = np.random.default_rng(0)
        names = [m for m, _ in MIX]
        orders = [
            list(rng.choice(names, n // CLIENTS, p=np.array(weights) / sum(weights))) for _ in range(CLIENTS)
        ]
        times = {m: [] for m in names}
        errors: list[str] = []
        start = time.perf_counter()
        threads = [
            threading.Thread(target=run_client, args=(address, o, params, times, errors)) for o in orders
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - start
        rss1 = rss_mb(proc.pid)
    finally:
        proc.terminate()
        proc.wait(60)
    rows = [
        f"CPU: {platform.processor() or platform.machine()} (2-core AMD EPYC VM, shared with other work); "
        f"{sum(len(v) for v in times.values())} requests from {CLIENTS} clients in {wall:.1f} s; errors on "
        f"good requests: {len(errors)}; server RSS {rss0:.0f} MB after warm-up, {rss1:.0f} MB at the end "
        f"({(rss1 / rss0 - 1) * 100:+.1f} %). Latency: wall at the client, queueing behind the other clients "
        "included (one request is served at a time).",
        "",
        "| method | alone: p50 (ms) | alone: p99 (ms) | loaded: requests | p50 (ms) | p99 (ms) | max (ms) |",
        "|---|---|---|---|---|---|---|",
    ]
    for method in names:
        ms = np.array(times[method]) * 1000
        p50, p99 = np.percentile(ms, [50, 99])
        a50, a99 = np.percentile(single[method], [50, 99])
        rows.append(
            f"| {method} | {a50:.2f} | {a99:.2f} | {len(ms)} | {p50:.2f} | {p99:.2f} | {ms.max():.2f} |"
        )
    if errors:
        rows.append("\nerrors: " + "; ".join(errors[:5]))
    print(write_result("serve", "\n".join(rows)))


if __name__ == "__main__":
    main()
