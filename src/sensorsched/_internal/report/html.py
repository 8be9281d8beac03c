"""``report/index.html``: every table and figure of a report in one self-contained page.

Figures are inlined (SVG as data URIs), tables sort by any column on a click on its header (a few lines
of script, no library), and the page loads nothing from anywhere.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .tables import fmt

__all__ = ["page"]

#: The summary column that counts rows worse than constant speed (:mod:`.gaps`): marked in the page.
WORSE = "worse_than_constant"

_STYLE = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1200px;padding:1em 2em;
color:#222}
h1{font-size:1.5em;margin-bottom:.2em}h2{margin-top:1.6em;border-bottom:1px solid #ddd;padding-bottom:.2em}
.meta{color:#555;font-size:.9em}.note{background:#fff6e0;border-left:4px solid #e0a000;padding:.4em .8em}
nav a{margin-right:1em}
.wrap{overflow-x:auto;max-height:32em;overflow-y:auto;border:1px solid #e4e4e4}
table{border-collapse:collapse;font-size:12px;font-variant-numeric:tabular-nums}
th,td{padding:2px 8px;border-bottom:1px solid #eee;text-align:right;white-space:nowrap}
th{position:sticky;top:0;background:#f4f4f4;cursor:pointer;user-select:none}
th[aria-sort=ascending]::after{content:" \\25B2"}th[aria-sort=descending]::after{content:" \\25BC"}
td.t,th.t{text-align:left}tbody tr:hover{background:#f7fbff}
figure{margin:1.2em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{color:#555;font-size:.9em}
td.warn{background:#fde2e2;color:#a00000;font-weight:600}tr.worse td{background:#fff0f0}
"""

_SCRIPT = """
document.querySelectorAll("table.sortable").forEach(function (table) {
  var heads = table.tHead.rows[0].cells;
  Array.prototype.forEach.call(heads, function (th, col) {
    th.addEventListener("click", function () {
      var asc = th.getAttribute("aria-sort") !== "ascending";
      Array.prototype.forEach.call(heads, function (h) { h.removeAttribute("aria-sort"); });
      th.setAttribute("aria-sort", asc ? "ascending" : "descending");
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      var key = function (r) {
        var t = r.cells[col].getAttribute("data-v") || r.cells[col].textContent;
        var x = parseFloat(t);
        return isNaN(x) ? t : x;
      };
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        if (typeof x === typeof y) { return (x < y ? -1 : x > y ? 1 : 0) * (asc ? 1 : -1); }
        return (typeof x === "number" ? -1 : 1);
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def _table(name: str, rows: Sequence[Mapping[str, Any]], cols: Sequence[str]) -> str:
    text_cols = {c for c in cols if any(isinstance(r.get(c), str) for r in rows)}

    def cls(c: str) -> str:
        return ' class="t"' if c in text_cols else ""

    head = "".join(f"<th{cls(c)} scope=\"col\">{html.escape(c)}</th>" for c in cols)
    body = []
    for r in rows:
        cells = []
        worse = r.get(WORSE) or 0
        for c in cols:
            v = r.get(c, "")
            data = f' data-v="{v!r}"' if isinstance(v, (float, int)) and not isinstance(v, bool) else ""
            if c == WORSE and worse:  # the visible mark: rows that constant speed beats on their own objective
                cells.append(f'<td class="warn"{data} title="{worse} row(s) worse than constant speed on the '
                             f'objective they planned for">\u26a0 {html.escape(fmt(v))}</td>')
                continue
            cells.append(f"<td{cls(c)}{data}>{html.escape(fmt(v))}</td>")
        body.append(('<tr class="worse">' if worse else "<tr>") + "".join(cells) + "</tr>")
    return (f'<div class="wrap"><table class="sortable" id="table-{name}"><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div>")


def caption(stem: str) -> str:
    """What a figure of the report shows, from its file name."""
    if stem.startswith("boxplot-"):
        return (f"Box plots of {stem[len('boxplot-'):]} per sweep point and schedule, a panel per evaluator "
                "(normalised where the objective has a reference; unbounded results counted above the panel).")
    if stem.startswith("sweep-"):
        norm = stem.endswith("-normalised")
        return (f"{stem}: the median against the swept key, with the interquartile band over trials and initial "
                f"positions, a line per schedule{' (normalised)' if norm else ''}.")
    if stem == "timeseries":
        return "The objectives against time from the first initial position; the steady-state window shaded."
    if stem.startswith("scenario"):
        return ("The scenario of the first trial" + (f" of {stem[len('scenario-'):]}" if "-" in stem else "")
                + ": the path coloured by speed, the sensing regions, the points with their W, the footprint at "
                "the start; a panel per schedule.")
    return stem


def _figure(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    mime = "image/svg+xml" if path.suffix == ".svg" else "image/png"
    name = html.escape(path.stem)
    files = " ".join(f'<a href="{html.escape(path.stem)}.{ext}">{ext.upper()}</a>' for ext in ("png", "svg", "pdf"))
    return (f'<figure id="fig-{name}"><img src="data:{mime};base64,{data}" alt="{html.escape(caption(path.stem))}">'
            f"<figcaption>{html.escape(caption(path.stem))} Files: {files}</figcaption></figure>")


def page(*, title: str, meta: Sequence[str], notes: Sequence[str],
         tables: Sequence[tuple[str, str, str, Sequence[Mapping[str, Any]], Sequence[str]]],
         figures: Sequence[Path]) -> str:
    """The page: ``tables`` are (id, heading, explanation, rows, columns); ``figures`` the SVG files."""
    parts = ["<!doctype html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    parts += [f'<p class="meta">{html.escape(m)}</p>' for m in meta]
    parts += [f'<p class="note">{html.escape(n)}</p>' for n in notes]
    links = [f'<a href="#{t[0]}">{html.escape(t[1])}</a>' for t in tables if t[3]]
    if figures:
        links.append('<a href="#figures">Figures</a>')
    parts.append("<nav>" + "".join(links) + "</nav>")
    for ident, heading, explanation, rows, cols in tables:
        if not rows:
            continue
        parts.append(f'<section id="{ident}"><h2>{html.escape(heading)}</h2>')
        if explanation:
            parts.append(f"<p>{html.escape(explanation)}</p>")
        parts.append(_table(ident, rows, cols) + "</section>")
    if figures:
        parts.append('<section id="figures"><h2>Figures</h2>')
        parts += [_figure(f) for f in figures]
        parts.append("</section>")
    parts.append(f"<script>{_SCRIPT}</script></body></html>")
    return "\n".join(parts) + "\n"
