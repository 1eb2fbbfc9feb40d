"""Paint chosen in the browser, kept in the rule file as ordinary `paint` lines.

The lines live in one delimited block, appended to the end of the main rule file the first
time (so they override the file's own paint lines, later lines winning) and rewritten in
place afterwards, wherever the user has moved it. Everything outside the block is kept byte
for byte; lines inside it that are not paint lines of the block's own form are kept too.
Faces are seed (generation 0) face indices, which `where face == K` selects:

    # >>> painted in the browser on seed cube (6 faces); facelsys watch rewrites this block
    paint Roof where face == 3 or face == 7
    # <<< end of painted faces

Lines are what the compiler takes them to be. It reads a file with Python's universal
newlines, so LF, CRLF and a lone CR end a line, and nothing else does: a form feed, a vertical
tab or U+2028 inside a line belongs to that line (`str.splitlines` would break there, and a
commented-out `# off\frule ...` would come back as an active rule). Every line keeps its own
ending, so a file is rewritten with the line endings it had.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable

BEGIN = "# >>> painted in the browser"
END = "# <<< end of painted faces"
FACES_PER_LINE = 12  # keeps lines readable and `or` chains shallow
_BLANKS = " \t\f"  # the grammar's whitespace within a line (its WS, less line endings)
_S = r"[ \t\f]"
_LINE_END = re.compile(r"(?<=\n)|(?<=\r)(?!\n)")  # after LF, or after a CR not before LF
_PAINT = re.compile(
    rf"paint{_S}+(?P<label>[A-Za-z_]\w*(?:{_S}*\([^()\n]*\))?){_S}+where{_S}+"
    rf"(?P<faces>face{_S}*=={_S}*[0-9]+(?:{_S}+or{_S}+face{_S}*=={_S}*[0-9]+)*)"
)
_FACE = re.compile(rf"face{_S}*=={_S}*([0-9]+)")


class PaintBlockError(ValueError):
    """The file's painted block cannot be rewritten safely (its end line is missing)."""


def split_lines(text: str) -> list[str]:
    """`text` as the compiler's lines, each with its own ending (LF, CRLF, CR or, last,
    none); `"".join` of them is `text` again."""
    lines = _LINE_END.split(text)
    return lines[:-1] if lines and not lines[-1] else lines


def _ending(line: str) -> str:
    return line[len(line.rstrip("\r\n")) :]


def _newline(lines: list[str]) -> str:
    """The file's usual line ending: the one most of its lines have (LF when none has)."""
    endings = Counter(_ending(line) for line in lines if _ending(line))
    return max(["\n", "\r\n", "\r"], key=lambda ending: endings[ending])


def _bare(line: str) -> str:
    return line.rstrip("\r\n").strip(_BLANKS)


def _block(lines: list[str]) -> tuple[int, int] | None:
    """(first, last) line numbers of the block, inclusive; None when there is none."""
    for first, line in enumerate(lines):
        if _bare(line).startswith(BEGIN):
            for last in range(first + 1, len(lines)):
                if _bare(lines[last]).startswith(END):
                    return first, last
            raise PaintBlockError(
                f"line {first + 1} starts the painted block but no line '{END}' ends it; "
                "add it back (or remove the block) to paint again"
            )
    return None


def _faces_of(lines: list[str]) -> dict[int, str]:
    faces: dict[int, str] = {}
    for line in lines:
        match = _PAINT.fullmatch(_bare(line))
        if match:
            label = re.sub(_S + "+", " ", match.group("label"))
            for face in _FACE.findall(match.group("faces")):
                faces[int(face)] = label
    return faces


def painted_faces(text: str) -> dict[int, str]:
    """Seed face -> label (as written, e.g. `Spike(0)`) of the block's paint lines."""
    lines = split_lines(text)
    span = _block(lines)
    return {} if span is None else _faces_of(lines[span[0] + 1 : span[1]])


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
    paint lines) in the block; `seed` names the seed in the block's first line.

    Only the block's lines change: every byte before and after it is kept. A new block goes
    at the end, after a blank line, in the file's usual line ending (a last line without an
    ending gets one first); a rewritten block keeps the ending of its first line, and its
    end line keeps its own (none, when the file ends there)."""
    lines = split_lines(text)
    span = _block(lines)
    current: dict[int, str] = {}
    kept: list[str] = []
    if span is not None:
        inside = lines[span[0] + 1 : span[1]]
        current = _faces_of(inside)
        kept = [line for line in inside if _bare(line) and not _PAINT.fullmatch(_bare(line))]
    for face in faces:
        current.pop(int(face), None)  # a repainted face moves to its new label's line
        if label is not None:
            current[int(face)] = label
    written = paint_lines(current)
    if span is None:
        if not written:
            return text
        newline = _newline(lines)
        if lines and not _ending(lines[-1]):
            lines[-1] += newline
        if lines and _bare(lines[-1]):
            lines.append(newline)
        last_ending = newline
    else:
        newline = _ending(lines[span[0]])
        last_ending = _ending(lines[span[1]])
    block = []
    if kept or written:
        block = [
            f"{BEGIN} on seed {seed}; facelsys watch rewrites this block{newline}",
            *kept,
            *(line + newline for line in written),
            END + last_ending,
        ]
    if span is None:
        lines.extend(block)
    else:
        lines[span[0] : span[1] + 1] = block
    return "".join(lines)
