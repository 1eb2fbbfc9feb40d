"""Paint chosen in the browser, kept in the rule file as ordinary `paint` lines.

The lines live in one delimited block, appended to the end of the main rule file the first
time (so they override the file's own paint lines, later lines winning) and rewritten in
place afterwards, wherever the user has moved it. Everything outside the block is kept byte
for byte; lines inside it that are not paint lines of the block's own form are kept too.
Faces of the seed are its face indices, which `where face == K` selects; faces of a later
generation are named by their paths (`facelsys.compiler.paths`) in `paint L at K on ...`
lines, which apply after generation K's steps (long lists wrap onto indented lines):

    # >>> painted in the browser on seed cube (6 faces); facelsys watch rewrites this block
    paint Roof where face == 3 or face == 7
    paint Spike(0) at 2 on 3/top/{sides.0-3, top}, 5/top/sides.1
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
from dataclasses import dataclass, field

from facelsys.compiler.diagnostics import FlsysError
from facelsys.compiler.paths import (
    MAX_PAINT_PATHS,
    MAX_PATH_CHARACTERS,
    PathText,
    canonical,
    check_shape,
    compact,
    expand,
    measure,
    parse_paths,
    single,
    wrapped,
)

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
_PATH_PAINT = re.compile(
    rf"paint{_S}+(?P<label>[A-Za-z_]\w*(?:{_S}*\([^()\n]*\))?){_S}+at{_S}+"
    rf"(?P<at>[0-9]+|final){_S}+on(?:{_S}+(?P<paths>.*))?"
)
_LABEL = re.compile(rf"[A-Za-z_]\w*(?:{_S}*\([^()\n\r]*\))?")
WIDTH = 96  # the longest line a path paint line is wrapped to (about)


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


@dataclass
class _Inside:
    """What a block holds: seed faces and face paths by label, and the lines of its own that
    are neither (kept as they are, in their order)."""

    faces: dict[int, str] = field(default_factory=dict)
    paths: dict[tuple[int | str, str], str] = field(default_factory=dict)
    kept: list[str] = field(default_factory=list)


def _open(text: str) -> bool:
    """Whether a path list goes on past this text: it ends with ',' or '{', or a '{' is
    not closed (where `paths.wrapped` breaks a line)."""
    bare = re.sub(r"#[^\n]*", "", text).rstrip()
    return not bare or bare.endswith((",", "{")) or bare.count("{") > bare.count("}")


def _read(lines: list[str]) -> _Inside:
    inside = _Inside()
    k = 0
    while k < len(lines):
        line = _bare(lines[k])
        match = _PAINT.fullmatch(line)
        if match:
            label = re.sub(_S + "+", " ", match.group("label"))
            for face in _FACE.findall(match.group("faces")):
                inside.faces[int(face)] = label
            k += 1
            continue
        match = _PATH_PAINT.fullmatch(line)
        if match:
            end, text = k + 1, match.group("paths") or ""
            while _open(text) and end < len(lines) and lines[end][:1] in _BLANKS:
                text += "\n" + lines[end].rstrip("\r\n")
                end += 1
            paths = _paths(text)
            if paths is not None:
                label = re.sub(_S + "+", " ", match.group("label"))
                at = match.group("at")
                when: int | str = at if at == "final" else int(at)
                for path in paths:
                    inside.paths.pop((when, path), None)  # later lines win: the last place
                    inside.paths[(when, path)] = label
                k = end
                continue
        if line:
            inside.kept.append(lines[k])
        k += 1
    return inside


def _paths(text: str) -> tuple[str, ...] | None:
    """The canonical paths of a path list, None when it does not read or names more paths
    than a program may (measured before any is expanded)."""
    try:
        read = parse_paths(PathText(text, "", 1, 1))
    except FlsysError:
        return None
    count, characters, _ = measure(read)
    if check_shape(read) or count > MAX_PAINT_PATHS or characters > MAX_PATH_CHARACTERS:
        return None
    return canonical(expand(read))


def painted_faces(text: str) -> dict[int, str]:
    """Seed face -> label (as written, e.g. `Spike(0)`) of the block's paint lines."""
    lines = split_lines(text)
    span = _block(lines)
    return {} if span is None else _read(lines[span[0] + 1 : span[1]]).faces


def painted_paths(text: str) -> dict[tuple[int | str, str], str]:
    """(generation, path) -> label (as written) of the block's `paint L at K on ...` lines;
    the generation is a number or "final"."""
    lines = split_lines(text)
    span = _block(lines)
    return {} if span is None else _read(lines[span[0] + 1 : span[1]]).paths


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


def path_paint_lines(paths: dict[tuple[int | str, str], str]) -> list[str]:
    """The block's path paint lines: by generation (final last), then label in first-painted
    order, each set of paths written briefly (`paths.compact`) and wrapped."""
    by_line: dict[tuple[int | str, str], list[str]] = {}
    for (at, path), label in paths.items():
        by_line.setdefault((at, label), []).append(path)
    lines = []
    order = sorted(by_line, key=lambda key: (key[0] == "final", key[0] if key[0] != "final" else 0))
    for at, label in order:
        lines += wrapped(f"paint {label} at {at} on", compact(by_line[(at, label)]), WIDTH)
    return lines


def with_painted_faces(text: str, faces: Iterable[int], label: str | None, seed: str) -> str:
    """`text` with seed `faces` painted `label` (None: unpainted, back to the file's own
    paint lines) in the block; `seed` names the seed in the block's first line.

    Only the block's lines change: every byte before and after it is kept. A new block goes
    at the end, after a blank line, in the file's usual line ending (a last line without an
    ending gets one first); a rewritten block keeps the ending of its first line, and its
    end line keeps its own (none, when the file ends there)."""

    def change(inside: _Inside) -> None:
        for face in faces:
            inside.faces.pop(int(face), None)  # a repainted face moves to its new label's line
            if label is not None:
                inside.faces[int(face)] = label

    return _rewritten(text, change, seed)


def with_painted_paths(
    text: str, generation: int | str, paths: Iterable[str], label: str | None, seed: str
) -> str:
    """`text` with the faces `paths` name at `generation` (a number, or "final") painted
    `label` (None: back to what the program gives them) in the block, as `paint L at K on`
    lines; `seed` names the seed in the block's first line. The block is kept and rewritten
    as `with_painted_faces` does (every byte outside it kept, line endings kept). Each path
    names one face, as `runtime.paths.face_paths` gives it (`.0` may be written or not;
    anything else is a ValueError); a repainted path moves to its new label's line."""
    if generation != "final" and (
        isinstance(generation, bool) or not isinstance(generation, int) or generation < 0
    ):
        raise ValueError(f"generation {generation!r}: a whole number from 0, or 'final'")
    if label is not None and not _LABEL.fullmatch(label):
        raise ValueError(f"{label[:40]!r} is not a label as a paint line writes it")
    named = []
    for path in paths:
        one = single(path) if isinstance(path, str) else None
        if one is None:
            raise ValueError(
                f"{str(path)[:60]!r} is not a face's path: the seed face's number, then "
                "/role.i per rewrite, e.g. 3/top/sides.1"
            )
        named.append(one)
        if len(named) > MAX_PAINT_PATHS:
            raise ValueError(f"more than {MAX_PAINT_PATHS:,} paths at once")

    def change(inside: _Inside) -> None:
        for path in named:
            inside.paths.pop((generation, path), None)
            if label is not None:
                inside.paths[(generation, path)] = label

    return _rewritten(text, change, seed)


def _rewritten(text: str, change, seed: str) -> str:
    lines = split_lines(text)
    span = _block(lines)
    inside = _Inside() if span is None else _read(lines[span[0] + 1 : span[1]])
    kept = inside.kept
    change(inside)
    written = paint_lines(inside.faces) + path_paint_lines(inside.paths)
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
