"""`index.html` of a sweep's folder: a contact sheet (a thumbnail per case) over the results
table, sortable by any column (click its header; again for descending) and filtered by what
is typed in the filter box, each row linking its mesh file. One page with its own script and
style, nothing fetched from anywhere (it works offline); the thumbnails and meshes are the
files beside it. The rows are a JSON block the page's script draws a page at a time, as text
nodes (no value is ever parsed as HTML); a sort or a filter works on all of them (up to
MAX_GALLERY_ROWS) in tens of milliseconds. Numbers sort as numbers, empty cells last.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from facelsys.base.atomic import atomic_write

# Rows the page holds (the table files have all): ~30 MB of JSON at 100,000; a page of a
# million rows would not open.
MAX_GALLERY_ROWS = 100_000
# Rows drawn at once: a page of the table (sorting and filtering work on all of them).
PAGE_ROWS = 200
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
.pager { margin-left: 1.5em; }
"""

_SCRIPT = """
(function () {
  // The rows are data (the JSON block above), drawn PAGE_ROWS at a time: a sort or a filter
  // orders an index array over precomputed keys and draws one page, so 100,000 rows cost
  // tens of milliseconds, not a reflow of every row of the table.
  const data = JSON.parse(document.getElementById("rows").textContent);
  const columns = data.columns, rows = data.rows, kinds = data.kinds;
  const PAGE_ROWS = data.page;
  const ID = 0, PICTURE = 1, MESH = 2, FIRST = 3;  // each row: id, picture, mesh, values...
  const body = document.getElementById("results").tBodies[0];
  const heads = Array.from(document.getElementById("results").tHead.rows[0].cells);
  function general(x) {  // Python's f"{x:.4g}", as the table files' readers see the value
    if (!Number.isFinite(x)) return String(x);
    const [mantissa, power] = x.toExponential(3).split("e");
    const exponent = Number(power);
    if (exponent < -4 || exponent >= 4) {
      const digits = mantissa.replace(/\\.?0+$/, "");
      const sign = exponent < 0 ? "-" : "+";
      return digits + "e" + sign + String(Math.abs(exponent)).padStart(2, "0");
    }
    return String(Number(x.toPrecision(4)));
  }
  function shown(value, kind) {
    if (value === null) return "";
    if (kind === "float" && typeof value === "number") return general(value);
    return String(value);
  }
  function key(value, kind) {  // null sorts last in both directions
    if (value === null) return null;
    if (kind === "text") return value;
    const number = typeof value === "number" ? value : Number(value.replace("inf", "Infinity"));
    return Number.isNaN(number) ? null : number;
  }
  const texts = rows.map(function (row) {
    const parts = [];
    for (let c = 0; c < columns.length; c++) parts.push(shown(row[FIRST + c], kinds[c]));
    parts.push(row[MESH] || "");
    return parts.join(" ").toLowerCase();
  });
  let order = rows.map(function (_, k) { return k; });
  let view = order, page = 0;
  function draw() {
    const pages = Math.max(1, Math.ceil(view.length / PAGE_ROWS));
    page = Math.min(page, pages - 1);
    const fragment = document.createDocumentFragment();
    for (const k of view.slice(page * PAGE_ROWS, (page + 1) * PAGE_ROWS)) {
      const row = rows[k], tr = document.createElement("tr");
      tr.id = row[ID];
      if (row[FIRST + data.status] !== "ok") tr.className = "failed";
      const picture = document.createElement("td");
      if (row[PICTURE]) {
        const img = document.createElement("img");
        img.src = row[PICTURE]; img.alt = row[ID]; img.loading = "lazy";
        picture.appendChild(img);
      }
      tr.appendChild(picture);
      for (let c = 0; c < columns.length; c++) {
        const td = document.createElement("td");
        const value = row[FIRST + c];
        td.className = kinds[c] !== "text" && value !== null ? "num" : columns[c] === "error"
          ? "error" : "";
        td.textContent = shown(value, kinds[c]);
        tr.appendChild(td);
      }
      const mesh = document.createElement("td");
      if (row[MESH]) {
        const link = document.createElement("a");
        link.href = row[MESH]; link.textContent = row[MESH];
        mesh.appendChild(link);
      }
      tr.appendChild(mesh);
      fragment.appendChild(tr);
    }
    body.replaceChildren(fragment);
    document.getElementById("shown").textContent = view.length.toLocaleString("en");
    document.getElementById("page").textContent = (page + 1) + " of " + pages;
    document.getElementById("previous").disabled = page === 0;
    document.getElementById("next").disabled = page >= pages - 1;
  }
  function filtered() {
    const words = document.getElementById("filter").value.toLowerCase().split(/\\s+/)
      .filter(Boolean);
    if (!words.length) return order;
    return order.filter(function (k) {
      return words.every(function (w) { return texts[k].includes(w); });
    });
  }
  heads.forEach(function (head, cell) {
    if (head.dataset.sortable === undefined) return;
    const c = cell - 1, kind = kinds[c];
    head.addEventListener("click", function () {
      const descending = head.getAttribute("aria-sort") === "ascending";
      heads.forEach(function (h) { h.removeAttribute("aria-sort"); });
      head.setAttribute("aria-sort", descending ? "descending" : "ascending");
      const keys = rows.map(function (row) { return key(row[FIRST + c], kind); });
      const sign = descending ? -1 : 1;
      const known = [], empty = [];
      for (let k = 0; k < rows.length; k++) (keys[k] === null ? empty : known).push(k);
      known.sort(kind === "text"
        ? function (a, b) {
          const x = keys[a], y = keys[b];
          return (x < y ? -sign : x > y ? sign : 0) || a - b;
        }
        : function (a, b) { return sign * (keys[a] - keys[b]) || a - b; });
      order = known.concat(empty);
      view = filtered(); page = 0; draw();
    });
  });
  document.getElementById("filter").addEventListener("input", function () {
    view = filtered(); page = 0; draw();
  });
  document.getElementById("previous").addEventListener("click", function () {
    page -= 1; draw();
  });
  document.getElementById("next").addEventListener("click", function () {
    page += 1; draw();
  });
  draw();
})();
"""


# Nothing but this page's own script and style, and images beside it: an escaped value that
# slipped through could still run nothing.
_POLICY = (
    "default-src 'none'; img-src 'self'; style-src 'unsafe-inline'; script-src 'unsafe-inline'"
)


def _kind(values: list[Any]) -> str:
    """A column's kind from its values: 'float' (shown as %.4g), 'int', or 'text'."""
    numbers = [v for v in values if isinstance(v, int | float) and not isinstance(v, bool)]
    if not numbers:
        return "text"
    return "float" if any(isinstance(v, float) for v in numbers) else "int"


def _cell(value: Any) -> Any:
    """A value as JSON the page reads exactly: a float that is not finite, or an int beyond
    a JavaScript number's 2**53, as its text (shown as is, sorted by its number)."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**53:
        return str(value)
    if isinstance(value, bool):
        return str(value).lower()
    return value


def _data(rows: Sequence[dict[str, Any]], names: list[str]) -> str:
    """The rows as the page's JSON block, safe inside <script> (every '<', '>' and '&'
    escaped, so no value can close the block or open a tag)."""
    kinds = [_kind([row.get(name) for row in rows]) for name in names]
    table = [
        [
            row.get("case_id"),
            row.get("picture") or None,
            row.get("mesh") or None,
            *(_cell(row.get(name)) for name in names),
        ]
        for row in rows
    ]
    data = {
        "columns": names,
        "kinds": kinds,
        "status": names.index("status"),
        "page": PAGE_ROWS,
        "rows": table,
    }
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return text.replace("&", "\\u0026").replace("<", "\\u003c").replace(">", "\\u003e")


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
<noscript><p>The table needs JavaScript; results.csv beside this page has every row.</p></noscript>
<input id="filter" type="search" placeholder="filter: words a row contains" aria-label="filter">
<span><span id="shown">{len(shown):,}</span> rows</span>
<span class="pager"><button id="previous" type="button">previous</button>
page <span id="page">1 of 1</span>
<button id="next" type="button">next</button></span>
<table id="results">
<thead><tr>{"".join(heads)}</tr></thead>
<tbody></tbody>
</table>
<script type="application/json" id="rows">{_data(shown, names)}</script>
<script>{_SCRIPT}</script>
</body>
</html>
"""
    with atomic_write(path, "w") as handle:
        handle.write(page)
