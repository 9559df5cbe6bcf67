"""Where benchmark tables go: printed by the script, and written to benchmarks/results/NAME.md."""

from pathlib import Path


def write_result(name: str, table: str) -> str:
    out = Path(__file__).parent / "results" / f"{name}.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(table + "\n")
    return table
