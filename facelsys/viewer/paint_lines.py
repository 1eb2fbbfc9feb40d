"""Paint chosen in the browser, kept in the rule file as ordinary `paint` lines.

The lines live in one delimited block, appended to the end of the main rule file the first
time (so they override the file's own paint lines, later lines winning) and rewritten in
place afterwards, wherever the user has moved it. Everything outside the block is kept byte
for byte; lines inside it that are not paint lines of the block's own form are kept too.
Faces are seed (generation 0) face indices, which `where face == K` selects:

    # >>> painted in the browser on seed cube (6 faces); facelsys watch rewrites this block
    paint Roof where face == 3 or face == 7
    # <<< end of painted faces
"""

from __future__ import annotations

import re
from collections.abc import Iterable

BEGIN = "# >>> painted in the browser"
END = "# <<< end of painted faces"
FACES_PER_LINE = 12  # keeps lines readable and `or` chains shallow
_PAINT = re.compile(
    r"paint\s+(?P<label>[A-Za-z_]\w*(?:\s*\([^()]*\))?)\s+where\s+"
    r"(?P<faces>face\s*==\s*\d+(?:\s+or\s+face\s*==\s*\d+)*)\s*"
)
_FACE = re.compile(r"face\s*==\s*(\d+)")


class PaintBlockError(ValueError):
    """The file's painted block cannot be rewritten safely (its end line is missing)."""


def _block(lines: list[str]) -> tuple[int, int] | None:
    """(first, last) line numbers of the block, inclusive; None when there is none."""
    for first, line in enumerate(lines):
        if line.lstrip().startswith(BEGIN):
            for last in range(first + 1, len(lines)):
                if lines[last].lstrip().startswith(END):
                    return first, last
            raise PaintBlockError(
                f"line {first + 1} starts the painted block but no line '{END}' ends it; "
                "add it back (or remove the block) to paint again"
            )
    return None


def painted_faces(text: str) -> dict[int, str]:
    """Seed face -> label (as written, e.g. `Spike(0)`) of the block's paint lines."""
    lines = text.splitlines()
    span = _block(lines)
    faces: dict[int, str] = {}
    if span is None:
        return faces
    for line in lines[span[0] + 1 : span[1]]:
        match = _PAINT.fullmatch(line.strip())
        if match:
            label = re.sub(r"\s+", " ", match.group("label"))
            for face in _FACE.findall(match.group("faces")):
                faces[int(face)] = label
    return faces


def paint_lines(faces: dict[int, str]) -> list[str]:
    """The block's paint lines: per label (in first-painted order), its faces ascending."""
    by_label: dict[str, list[int]] = {}
    for face, label in faces.items():
        by_label.setdefault(label, []).append(face)
    lines = []
    for label, chosen in by_label.items():
        chosen.sort()
        for start in range(0, len(chosen), FACES_PER_LINE):
            terms = " or ".join(f"face == {f}" for f in chosen[start : start + FACES_PER_LINE])
            lines.append(f"paint {label} where {terms}")
    return lines


def with_painted_faces(text: str, faces: Iterable[int], label: str | None, seed: str) -> str:
    """`text` with seed `faces` painted `label` (None: unpainted, back to the file's own
    paint lines) in the block; `seed` names the seed in the block's first line."""
    newline = "\r\n" if "\r\n" in text else "\n"
    lines = text.splitlines()
    span = _block(lines)
    current = painted_faces(text)
    kept: list[str] = []
    if span is not None:
        kept = [
            line
            for line in lines[span[0] + 1 : span[1]]
            if line.strip() and not _PAINT.fullmatch(line.strip())
        ]
    for face in faces:
        current.pop(int(face), None)  # a repainted face moves to its new label's line
        if label is not None:
            current[int(face)] = label
    body = [*kept, *paint_lines(current)]
    block = (
        [
            f"{BEGIN} on seed {seed}; facelsys watch rewrites this block",
            *body,
            END,
        ]
        if body
        else []
    )
    if span is not None:
        lines[span[0] : span[1] + 1] = block
    elif block:
        if lines and lines[-1].strip():
            lines.append("")
        lines.extend(block)
    return newline.join(lines) + newline if lines else ""
