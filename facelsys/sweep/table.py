"""The results table of a sweep: one row per case, written as `results.parquet` and
`results.csv` together (one atomic commit of both files, facelsys.base.atomic), so a Ctrl-C or
a crash at any moment leaves the two as they were after the last batch, agreeing.

The schema is fixed (`COLUMNS`, in this order, with the param columns `param_<name>` of the
rule file's declared params after `case_id`); the README's Sweeps section documents each
column. Parquet carries the types; the CSV writes floats in Python's shortest round-trip form
and a missing value as an empty field, so both read back to the same values.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from facelsys.base.atomic import atomic_files

PARQUET, CSV = "results.parquet", "results.csv"

# name -> type ("string", "int64", "float64", "bool"); after case_id come the param columns.
COLUMNS: dict[str, str] = {
    "case_id": "string",
    "seed": "int64",
    "generations": "int64",
    "status": "string",  # ok, invalid, not printable, over budget, error, crashed
    "vertices": "int64",
    "edges": "int64",
    "faces": "int64",
    "euler": "int64",
    "genus": "int64",
    "volume": "float64",
    "bbox_x": "float64",
    "bbox_y": "float64",
    "bbox_z": "float64",
    "valid": "bool",
    "printable": "string",  # yes, notes only, no, not checked
    "findings": "int64",
    "defects": "int64",
    "notes": "int64",
    "findings_self_intersection": "int64",
    "findings_short_edge": "int64",
    "findings_thin_wall": "int64",
    "findings_float32": "int64",
    "findings_non_planar": "int64",
    "seconds": "float64",
    "peak_memory_bytes": "int64",
    "error_kind": "string",
    "error": "string",
    "mesh": "string",
    "picture": "string",
    "worker": "string",
}
PARAM_PREFIX = "param_"


def columns(params: Sequence[str]) -> dict[str, str]:
    """The table's columns for a rule file with these declared params."""
    names = list(COLUMNS.items())
    return dict([names[0], *((PARAM_PREFIX + p, "float64") for p in params), *names[1:]])


def _pyarrow():
    try:
        import pyarrow  # lazy: start-up (only sweeps write Parquet)
        import pyarrow.parquet  # lazy: start-up
    except ImportError:
        raise ValueError("facelsys sweep needs pyarrow: pip install 'facelsys[sweep]'") from None
    return pyarrow


def read_rows(folder: Path) -> list[dict[str, Any]]:
    """The rows of the table in `folder` (none when it has no table yet)."""
    path = folder / PARQUET
    if not path.exists():
        return []
    pa = _pyarrow()
    try:
        table = pa.parquet.read_table(path)
    except (pa.ArrowException, OSError) as error:
        raise ValueError(f"{path}: not a results table this command can read ({error})") from None
    return table.to_pylist()


def write_rows(folder: Path, rows: Iterable[dict[str, Any]], schema: dict[str, str]) -> None:
    """`rows` (every column of `schema`, missing ones empty) as both files, committed at once."""
    pa = _pyarrow()
    rows = list(rows)
    types = {
        "string": pa.string(),
        "int64": pa.int64(),
        "float64": pa.float64(),
        "bool": pa.bool_(),
    }
    table = pa.table(
        {
            name: pa.array([row.get(name) for row in rows], type=types[kind])
            for name, kind in schema.items()
        }
    )
    parquet = io.BytesIO()
    pa.parquet.write_table(table, parquet)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(schema)
    for row in rows:
        writer.writerow([_cell(row.get(name)) for name in schema])
    with atomic_files([folder / PARQUET, folder / CSV], "wb") as (binary, comma):
        binary.write(parquet.getvalue())
        comma.write(text.getvalue().encode("utf-8"))


def _cell(value: Any) -> str:
    """A CSV field: empty for a missing value, floats as repr (they read back exactly)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def read_csv(path: Path, schema: dict[str, str]) -> list[dict[str, Any]]:
    """The CSV's rows with `schema`'s types (how the tests check that both files agree)."""
    parse = {
        "string": str,
        "int64": int,
        "float64": float,
        "bool": lambda text: text == "true",
    }
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        return [
            {
                name: (parse[schema[name]](text) if text != "" else None)
                for name, text in row.items()
            }
            for row in reader
        ]
