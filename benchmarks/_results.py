"""Where benchmark tables go: printed by the script, and written to benchmarks/results/NAME.md."""

import statistics
import time
from pathlib import Path

import numpy as np


def write_result(name: str, table: str) -> str:
    out = Path(__file__).parent / "results" / f"{name}.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(table + "\n")
    return table


def median_time(run, repeat: int = 3):
    """(median wall seconds of `repeat` calls of `run`, the last call's result)."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def half_width_rows(names, widths: np.ndarray) -> list[str]:
    """A Markdown table of a kick atlas's box half-widths (rad): min, median, max per box parameter."""
    return [
        "| box parameter | half-width min (rad) | median | max |",
        "|---|---|---|---|",
        *[
            f"| {n} | {widths[:, i].min():.4f} | {np.median(widths[:, i]):.4f} | {widths[:, i].max():.4f} |"
            for i, n in enumerate(names)
        ],
    ]
