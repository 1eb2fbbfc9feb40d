"""`index.html` of a sweep's folder: a contact sheet (a thumbnail per case) over the results
table, sortable by any column (click its header; again for descending) and filtered by what
is typed in the filter box, each row linking its mesh file. One page with its own script and
style, nothing fetched from anywhere (it works offline); the thumbnails and meshes are the
files beside it. Every value is HTML-escaped; numbers sort as numbers, empty cells last.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from facelsys.base.atomic import atomic_write

# Rows the page shows (the table files have all): a page of a million rows would not open.
MAX_GALLERY_ROWS = 5000
# Columns of the table shown, in this order after the params (the files have every column).
SHOWN = (
    "seed",
    "generations",
    "status",
    "faces",
    "vertices",
    "genus",
    "volume",
    "bbox_x",
    "bbox_y",
    "bbox_z",
    "printable",
    "defects",
    "seconds",
    "peak_memory_bytes",
    "error",
)

_STYLE = """
body { font: 14px system-ui, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.3em; margin: 0 0 .3em; }
#filter { font-size: 1em; padding: .3em; width: 24em; margin: .6em 0; }
table { border-collapse: collapse; }
th, td { border-bottom: 1px solid #ddd; padding: .25em .5em; text-align: left; }
th { cursor: pointer; background: #f3f3f3; position: sticky; top: 0; user-select: none; }
th[aria-sort="ascending"]::after { content: " \\25B2"; }
th[aria-sort="descending"]::after { content: " \\25BC"; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.error { max-width: 28em; color: #a00; font-size: .9em; }
img { width: 160px; height: 120px; object-fit: contain; background: #fff; border: 1px solid #eee; }
tr.failed td { background: #fff4f4; }
"""

_SCRIPT = """
(function () {
  const table = document.getElementById("results");
  const body = table.tBodies[0];
  const heads = Array.from(table.tHead.rows[0].cells);
  function key(row, column) {
    const cell = row.cells[column];
    const value = cell.dataset.value;
    if (value === undefined || value === "") return null;
    const number = Number(value);
    return cell.classList.contains("num") && !Number.isNaN(number) ? number : value;
  }
  heads.forEach(function (head, column) {
    if (head.dataset.sortable === undefined) return;
    head.addEventListener("click", function () {
      const descending = head.getAttribute("aria-sort") === "ascending";
      heads.forEach(function (h) { h.removeAttribute("aria-sort"); });
      head.setAttribute("aria-sort", descending ? "descending" : "ascending");
      const rows = Array.from(body.rows);
      rows.sort(function (a, b) {
        const x = key(a, column), y = key(b, column);
        if (x === null || y === null) return (x === null) - (y === null);
        const order = x < y ? -1 : x > y ? 1 : 0;
        return descending ? -order : order;
      });
      rows.forEach(function (row) { body.appendChild(row); });
    });
  });
  const filter = document.getElementById("filter");
  filter.addEventListener("input", function () {
    const words = filter.value.toLowerCase().split(/\\s+/).filter(Boolean);
    let shown = 0;
    Array.from(body.rows).forEach(function (row) {
      const text = row.textContent.toLowerCase();
      const keep = words.every(function (w) { return text.includes(w); });
      row.hidden = !keep;
      shown += keep;
    });
    document.getElementById("shown").textContent = shown;
  });
})();
"""


# Nothing but this page's own script and style, and images beside it: an escaped value that
# slipped through could still run nothing.
_POLICY = (
    "default-src 'none'; img-src 'self'; style-src 'unsafe-inline'; script-src 'unsafe-inline'"
)


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_gallery(
    path: Path, title: str, rows: Sequence[dict[str, Any]], params: Sequence[str], note: str
) -> None:
    """The page at `path` (atomic) for `rows` (the first MAX_GALLERY_ROWS of them)."""
    shown = rows[:MAX_GALLERY_ROWS]
    names = [f"param_{p}" for p in params] + list(SHOWN)
    heads = ["<th>picture</th>"]
    for name in names:
        label = name.removeprefix("param_")
        heads.append(f'<th data-sortable title="{html.escape(name)}">{html.escape(label)}</th>')
    heads.append("<th>mesh</th>")
    lines = []
    for row in shown:
        cells = []
        picture = row.get("picture")
        if picture:
            src = html.escape(picture)
            cells.append(
                f'<td><img src="{src}" alt="{html.escape(row["case_id"])}" loading="lazy"></td>'
            )
        else:
            cells.append("<td></td>")
        for name in names:
            value = row.get(name)
            numeric = isinstance(value, int | float) and not isinstance(value, bool)
            kind = "num" if numeric else "error" if name == "error" else ""
            data = "" if value is None else repr(value) if isinstance(value, float) else str(value)
            shown_text = html.escape(_text(value))
            cells.append(f'<td class="{kind}" data-value="{html.escape(data)}">{shown_text}</td>')
        mesh = row.get("mesh")
        cells.append(
            f'<td><a href="{html.escape(mesh)}">{html.escape(mesh)}</a></td>'
            if mesh
            else "<td></td>"
        )
        failed = ' class="failed"' if row.get("status") != "ok" else ""
        lines.append(f'<tr id="{html.escape(row["case_id"])}"{failed}>{"".join(cells)}</tr>')
    more = (
        f" The page shows the first {len(shown):,}; the table files have all {len(rows):,}."
        if len(rows) > len(shown)
        else ""
    )
    page = f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_POLICY}">
<title>{html.escape(title)}</title>
<style>{_STYLE}</style>
</head>
<body>
<h1>{html.escape(title)}</h1>
<p>{html.escape(note + more)} Click a column's header to sort by it.</p>
<input id="filter" type="search" placeholder="filter: words a row contains" aria-label="filter">
<span><span id="shown">{len(shown)}</span> rows shown</span>
<table id="results">
<thead><tr>{"".join(heads)}</tr></thead>
<tbody>
{chr(10).join(lines)}
</tbody>
</table>
<script>{_SCRIPT}</script>
</body>
</html>
"""
    with atomic_write(path, "w") as handle:
        handle.write(page)
