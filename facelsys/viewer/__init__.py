"""The browser viewer: one self-contained HTML page (template and WebGL code shipped as package
data, the mesh embedded as base64 typed arrays), also served live by `facelsys watch`."""

from __future__ import annotations

import base64
import html
import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

from facelsys.base.atomic import atomic_write
from facelsys.core.mesh import PolyMesh
from facelsys.render import EDGE_LIMIT
from facelsys.viewer.payload import SEED_FACE, mesh_payload

__all__ = ["SEED_FACE", "mesh_payload", "page", "write_view"]


def _asset(name: str) -> str:
    return resources.files("facelsys.viewer").joinpath(name).read_text(encoding="utf-8")


def page(title: str, config: dict[str, Any], payload: bytes | None = None) -> str:
    """The viewer page: `config` for the script (mode "static" or "live", edges, ...), and the
    mesh payload embedded (static) or none (live: fetched from the server)."""
    settings = json.dumps({"title": title, **config}).replace("</", "<\\/")
    parts = {
        "TITLE": html.escape(title),
        "CONFIG": settings,
        "SCRIPT": _asset("viewer.js"),
        "MESH": base64.b64encode(payload).decode("ascii") if payload is not None else "",
    }
    # one pass over the template, so nothing inserted is ever read as a placeholder
    return re.sub(r"\{\{([A-Z]+)\}\}", lambda match: parts[match.group(1)], _asset("viewer.html"))


def write_view(mesh: PolyMesh, path: str | Path, title: str, summary: str = "") -> int:
    """Write the static viewer page of `mesh` to `path` (atomically); its size in bytes."""
    payload = mesh_payload(mesh, {"summary": summary})
    text = page(title, {"mode": "static", "edges": mesh.n_faces <= EDGE_LIMIT}, payload)
    with atomic_write(path, "w") as handle:
        handle.write(text)
    return len(text)
