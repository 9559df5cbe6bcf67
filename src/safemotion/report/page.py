"""One self-contained `report.html`: the 3D viewer (an iframe whose page is inlined), the plots (PNG
inlined as data URIs), the certificate as a sortable table, the solver record and the physics replay.
Nothing is fetched when it opens: it reads from disk, offline."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from safemotion.certify.certificate import Certificate
from safemotion.io import write_text


def image(path: Path, caption: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return (
        f'<figure><img class="plot" alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def certificate_table(cert: Certificate) -> str:
    """One row per constraint: its worst margin (% of its range; negative = bound over the limit), the
    rigorous upper bound of g (g ≤ 0 required) and the time interval where it is worst."""
    rows = []
    for r in sorted(cert.worst(), key=lambda r: r["margin_pct"]):
        lo, hi = r["argmax"]
        state = "ok" if r["upper"] <= 0 else ("violated" if r["lower"] > 0 else "undecided")
        rows.append(
            f'<tr class="{state}"><td>{html.escape(r["constraint"])}</td><td>{html.escape(r["kind"])}</td>'
            f'<td data-v="{r["margin_pct"]:.9g}">{r["margin_pct"]:.3f}</td>'
            f'<td data-v="{r["upper"]:.9g}">{r["upper"]:.5g}</td>'
            f'<td data-v="{lo:.9g}">[{lo:.4f}, {hi:.4f}]</td><td>{state}</td></tr>'
        )
    st = cert.stats
    caption = (
        f"{cert.status.upper()}: {len(cert.constraints)} continuous constraints × {cert.upper.shape[1]} "
        f"intervals, {st.get('boxes', '?')} interval boxes, {st.get('points', '?')} points. Margin: how far "
        "the rigorous bound stays inside the limit, in % of the constraint's range. Click a heading to sort."
    )
    head = "".join(
        f'<th data-col="{i}">{h}</th>'
        for i, h in enumerate(
            ("constraint", "kind", "worst margin (%)", "upper bound of g", "where (s)", "verdict")
        )
    )
    return (
        f'<table id="certificate" class="sortable"><caption>{html.escape(caption)}</caption>'
        f"<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )


def record(title: str, data) -> str:
    text = json.dumps(data, indent=1, default=_plain)
    return f"<details><summary>{html.escape(title)}</summary><pre>{html.escape(text)}</pre></details>"


def _plain(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)


def facts(rows: list[tuple[str, str]]) -> str:
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    return f'<table class="facts">{body}</table>'


def write_page(path: Path, title: str, viewer_page: str, sections: list[tuple[str, str]]) -> Path:
    """Write `path` atomically: title, viewer, then each (heading, html) section."""
    body = "".join(f"<section><h2>{html.escape(h)}</h2>{content}</section>" for h, content in sections)
    text = PAGE.format(title=html.escape(title), viewer=html.escape(viewer_page, quote=True), body=body)
    return write_text(path, text)


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; img-src data:; \
style-src 'unsafe-inline';
 script-src 'unsafe-inline'; frame-src 'self' about: data:; child-src 'self' about: data:">
<style>
body {{font: 14px/1.4 system-ui, sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 16px; color: #222}}
#viewer {{width: 100%; height: 62vh; min-height: 420px; border: 1px solid #ccc}}
figure {{margin: 8px 0; display: inline-block; max-width: 100%}} img.plot {{max-width: 100%}}
figcaption {{color: #555; font-size: 12px}}
table {{border-collapse: collapse; font-size: 12px}} td, th {{border: 1px solid #ddd; padding: 2px 6px}}
table.sortable th {{cursor: pointer; background: #f3f3f3}} tr.violated td {{background: #fdd}}
tr.undecided td {{background: #ffd}} table.facts th {{text-align: left; background: #f7f7f7}}
pre {{font-size: 11px; max-height: 400px; overflow: auto; background: #f7f7f7}}
</style></head>
<body><h1>{title}</h1>
<iframe id="viewer" title="3D view" sandbox="allow-scripts" srcdoc="{viewer}"></iframe>
{body}
<script>
for (const table of document.querySelectorAll("table.sortable")) {{
  for (const th of table.querySelectorAll("th")) {{
    th.onclick = () => {{
      const col = +th.dataset.col, body = table.tBodies[0], up = th.dataset.dir !== "up";
      th.dataset.dir = up ? "up" : "down";
      const key = r => {{ const c = r.cells[col]; return c.dataset.v !== undefined ? parseFloat(c.dataset.v)
                                                                                  : c.textContent; }};
      const rows = Array.from(body.rows).sort((a, b) => {{ const x = key(a), y = key(b);
        return (x < y ? -1 : x > y ? 1 : 0) * (up ? 1 : -1); }});
      for (const r of rows) body.appendChild(r);
    }};
  }}
}}
</script></body></html>
"""
