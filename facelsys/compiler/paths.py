"""Face paths: the text after `on` in `paint Roof at 2 on 3/top/sides.1, 5/top`.

A path names one face by where it came from: its seed face's index, then one segment per
rewrite that made it, the role's name and `.i` its index there (the `i` a rule sees; `.0` may
be left out). Where a role has several faces with one `i` under one parent (the bands of
`extrude(segments: 3)`'s sides, the five triangles of `icosahedral`'s corners, a scheme's
vertex faces), a second number says which, counting from 0 in the order the operator or
scheme makes them: `sides.1.2` is side 1 of the third band. Faces a step keeps, and faces
`keep`/`relabel` give a label, add no segment.

Many faces at once: a range `a-b` (both ends included) stands for each number from a to b,
in a seed index or a role index, and braces group what follows a common part: `0-5/top`,
`3/top/{sides.0-3, top}`, `{2, 4}/top/sides.1`. Whitespace and comments may follow a comma
or an opening brace, so a long list wraps over lines.

The parser here reads one such list (one token of the grammar, `PATHS`) without Lark: a list
of 20,000 paths is one token, parsed in milliseconds. Every error is located in the file.
The compiler keeps a paint's paths expanded and canonical (`.0` left out, sorted, each
once); `compact` writes such a set back as few, short items (the printer and the page's
painted block use it).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

from facelsys.compiler.diagnostics import FlsysError, FlsysSyntaxError, FlsysValueError, Span

# Bounds on what one program may ask for: paths after expansion (all paint lines; a million
# is every face of a big generation), the characters of their canonical text, segments in
# one path (more than 1,000 generations of 64 nested operators make), brace nesting, one
# number. The text a run hashes is at most MAX_PATH_CHARACTERS, in bounded memory.
MAX_PAINT_PATHS = 1_000_000
MAX_PATH_CHARACTERS = 32 << 20
MAX_PATH_SEGMENTS = 100_000
MAX_PATH_NESTING = 32
MAX_PATH_NUMBER = 2**31 - 1

_TOKEN = re.compile(
    r"(?P<blank>(?:[ \t\f\r\n]+|#[^\n]*)+)|(?P<number>[0-9]+)|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<punct>[./{},\-])|(?P<bad>.)",
    re.DOTALL,
)


@dataclass(frozen=True)
class PathText:
    """Where a path list's text stands in its file, to locate what is found in it."""

    text: str
    file: str
    line: int
    column: int

    def span(self, offset: int, length: int = 1) -> Span:
        before = self.text.count("\n", 0, offset)
        column = offset - self.text.rfind("\n", 0, offset) if before else self.column + offset
        line = self.line + before
        return Span(self.file, line, column, line, column + max(1, length))


class Atom(NamedTuple):
    """One step of a path as written: a seed index (role None) or a role segment, each number
    a range `low..high` (equal for a single number); `offset`/`length`: where in the text.
    (A named tuple: a list of 20,000 paths makes 100,000 of them.)"""

    role: str | None
    low: int
    high: int
    rank_low: int
    rank_high: int
    offset: int
    length: int

    @property
    def count(self) -> int:
        return (self.high - self.low + 1) * (self.rank_high - self.rank_low + 1)

    def texts(self) -> list[str]:
        """Each path step this atom stands for, canonical."""
        if self.role is None:
            return [str(k) for k in range(self.low, self.high + 1)]
        return [
            segment_text(self.role, index, rank)
            for index in range(self.low, self.high + 1)
            for rank in range(self.rank_low, self.rank_high + 1)
        ]


class Group(NamedTuple):
    """`{a, b/c, ...}`: each alternative (a sequence) in turn, where the group stands."""

    alternatives: tuple[tuple[Atom | Group, ...], ...]
    offset: int


Sequence_ = tuple[Atom | Group, ...]


@dataclass(frozen=True)
class PathList:
    """A parsed path list: its items (sequences of atoms and groups joined by '/')."""

    items: tuple[Sequence_, ...]
    where: PathText


def segment_text(role: str, index: int, rank: int = 0) -> str:
    """`role`, `role.i` or `role.i.r`: `.0` left out at the end."""
    if rank:
        return f"{role}.{index}.{rank}"
    return f"{role}.{index}" if index else role


class _Scanner:
    """Recursive descent over the tokens of one path list, its depth bounded."""

    def __init__(self, where: PathText) -> None:
        self.where = where
        # Tokens one at a time (a 1 MiB list is half a million of them): the next one, and
        # where the last one taken ended.
        self.tokens = (
            (m.lastgroup, m.group(), m.start())
            for m in _TOKEN.finditer(where.text)
            if m.lastgroup != "blank"
        )
        self.next: tuple[str | None, str, int] = next(self.tokens, (None, "", len(where.text)))
        self.end = 0

    def error(self, message: str, offset: int, length: int = 1, hint: str | None = None):
        return FlsysSyntaxError(message, self.where.span(offset, length), hint)

    def peek(self) -> tuple[str | None, str, int]:
        return self.next

    def advance(self) -> None:
        _, text, offset = self.next
        self.end = offset + len(text)
        self.next = next(self.tokens, (None, "", len(self.where.text)))

    def take(self, value: str, touching: bool = False) -> bool:
        """Take the punctuation `value` if it comes next (`touching`: right after the last
        token, as inside an atom: `sides.1`, `0-3`, no blank between)."""
        kind, text, offset = self.next
        if kind == "punct" and text == value and (not touching or offset == self.end):
            self.advance()
            return True
        return False

    def items(self, depth: int) -> tuple[Sequence_, ...]:
        items = [self.sequence(depth)]
        while self.take(","):
            items.append(self.sequence(depth))
        return tuple(items)

    def sequence(self, depth: int) -> Sequence_:
        units = [self.unit(depth)]
        while self.take("/"):
            if len(units) == MAX_PATH_SEGMENTS:
                _, text, offset = self.peek()
                raise FlsysValueError(
                    f"a path of more than {MAX_PATH_SEGMENTS:,} segments",
                    self.where.span(offset, len(text)),
                    "no run makes faces that deep (each segment is one rewrite of the face)",
                )
            units.append(self.unit(depth))
        return tuple(units)

    def unit(self, depth: int) -> Atom | Group:
        kind, text, offset = self.peek()
        if kind == "punct" and text == "{":
            if depth >= MAX_PATH_NESTING:
                raise self.error(
                    f"paths nested deeper than {MAX_PATH_NESTING} braces", offset, 1,
                    "write the paths out, or group fewer levels",
                )  # fmt: skip
            self.advance()
            alternatives = self.items(depth + 1)
            kind, text, end = self.peek()
            if not (kind == "punct" and text == "}"):
                raise self.error(
                    f"expected ',' or '}}', got {_shown(text)}", end, len(text) or 1,
                    f"the '{{' at {self.where.span(offset)} is not closed",
                )  # fmt: skip
            self.advance()
            return Group(alternatives, offset)
        if kind == "number":
            self.advance()
            low, high = self.range(text, offset)
            return Atom(None, low, high, 0, 0, offset, self.end - offset)
        if kind == "name":
            self.advance()
            low = high = rank_low = rank_high = 0
            if self.take(".", touching=True):
                low, high = self.number("the role index")
                if self.take(".", touching=True):
                    rank_low, rank_high = self.number("the rank")
            return Atom(text, low, high, rank_low, rank_high, offset, self.end - offset)
        raise self.error(
            f"expected a seed face number, a role name or '{{', got {_shown(text)}",
            offset,
            len(text) or 1,
            "a path is the seed face's number, then '/role.i' per rewrite: 3/top/sides.1",
        )

    def number(self, what: str) -> tuple[int, int]:
        kind, text, offset = self.peek()
        if kind != "number" or offset != self.end:
            raise self.error(
                f"expected a number ({what}), got {_shown(text)}", offset, len(text) or 1,
                "a role segment is 'role', 'role.i' or 'role.i.k', e.g. sides.2",
            )  # fmt: skip
        self.advance()
        return self.range(text, offset)

    def range(self, text: str, offset: int) -> tuple[int, int]:
        low = self.whole(text, offset)
        if not self.take("-", touching=True):
            return low, low
        kind, high_text, high_offset = self.peek()
        if kind != "number" or high_offset != self.end:
            raise self.error(
                f"expected the end of the range, got {_shown(high_text)}", high_offset,
                len(high_text) or 1, "a range is 'a-b', both ends included: sides.0-3",
            )  # fmt: skip
        self.advance()
        high = self.whole(high_text, high_offset)
        if high < low:
            raise FlsysValueError(
                f"the range {low}-{high} is empty",
                self.where.span(offset, high_offset + len(high_text) - offset),
                f"write {high}-{low}",
            )
        return low, high

    def whole(self, text: str, offset: int) -> int:
        if len(text) > 10 or int(text) > MAX_PATH_NUMBER:
            raise FlsysValueError(
                f"the number {text[:20]}{'...' if len(text) > 20 else ''} is too large for a "
                f"path (at most {MAX_PATH_NUMBER:,})",
                self.where.span(offset, len(text)),
            )
        return int(text)


def _shown(text: str) -> str:
    return repr(text[:20]) if text else "the end of the list"


# One step of a valid list per match: an atom whole, or a '/', ',', '{', '}' (blanks and
# comments before it), or the end; anything else is a mistake the careful scanner explains.
_FAST = re.compile(
    r"(?:[ \t\f\r\n]|#[^\n]*)*"
    r"(?:(?P<seed>[0-9]{1,10})(?:-(?P<high>[0-9]{1,10}))?(?![0-9A-Za-z_.\-])"
    r"|(?P<role>[A-Za-z_][A-Za-z0-9_]*)(?:\.(?P<i>[0-9]{1,10})(?:-(?P<ih>[0-9]{1,10}))?"
    r"(?:\.(?P<r>[0-9]{1,10})(?:-(?P<rh>[0-9]{1,10}))?)?)?(?![0-9A-Za-z_.\-])"
    r"|(?P<punct>[/{},])|(?P<end>$))",
)


class _Mistake(Exception):
    """The fast reading stopped: the careful one says where and why."""


def _fast(text: str) -> tuple[Sequence_, ...]:
    """The items of a list that has no mistake, in one pass of `_FAST` matches and no
    recursion (a stack of open braces); `_Mistake` at anything else."""
    items: list[Sequence_] = []
    open_groups: list[tuple[list[Sequence_], list, int]] = []  # alternatives, outer, '{'
    sequence: list = []
    want_unit = True
    position = 0
    while True:
        m = _FAST.match(text, position)
        if m is None:
            raise _Mistake
        position = m.end()
        if want_unit:
            start = m.start("seed") if m["seed"] is not None else m.start("role")
            if m["seed"] is not None:
                low = int(m["seed"])
                high = low if m["high"] is None else int(m["high"])
                if high > MAX_PATH_NUMBER or high < low:
                    raise _Mistake
                sequence.append(Atom(None, low, high, 0, 0, start, position - start))
            elif m["role"] is not None:
                low = int(m["i"] or 0)
                high = low if m["ih"] is None else int(m["ih"])
                rank = int(m["r"] or 0)
                rank_high = rank if m["rh"] is None else int(m["rh"])
                if max(high, rank_high) > MAX_PATH_NUMBER or high < low or rank_high < rank:
                    raise _Mistake
                sequence.append(
                    Atom(m["role"], low, high, rank, rank_high, start, position - start)
                )
            elif m["punct"] == "{" and len(open_groups) < MAX_PATH_NESTING:
                open_groups.append(([], sequence, m.start("punct")))
                sequence = []
                continue
            else:
                raise _Mistake
            want_unit = False
            continue
        punct = m["punct"]
        if punct == "/" and len(sequence) < MAX_PATH_SEGMENTS:
            want_unit = True
        elif punct == ",":
            (open_groups[-1][0] if open_groups else items).append(tuple(sequence))
            sequence, want_unit = [], True
        elif punct == "}" and open_groups:
            alternatives, outer, at = open_groups.pop()
            alternatives.append(tuple(sequence))
            sequence = outer
            sequence.append(Group(tuple(alternatives), at))
        elif m["end"] is not None and not open_groups:
            items.append(tuple(sequence))
            return tuple(items)
        else:
            raise _Mistake


def parse_paths(where: PathText) -> PathList:
    """The path list in `where.text`; a located FlsysError at its first mistake. A valid list
    is read in one fast pass; a list with a mistake again, carefully, to explain it."""
    try:
        return PathList(_fast(where.text), where)
    except _Mistake:
        pass
    scanner = _Scanner(where)
    items = scanner.items(0)
    kind, text, offset = scanner.peek()
    if kind is not None:
        raise scanner.error(
            f"unexpected {_shown(text)} in the path list",
            offset,
            len(text),
            "paths are separated by ',': 3/top, 5/top/sides.1",
        )
    return PathList(items, where)


# -- expansion ----------------------------------------------------------------------------


def check_shape(paths: PathList) -> list[FlsysError]:
    """Errors for atoms in the wrong place: each path starts with a seed face number and goes
    on with role segments."""
    errors: list[FlsysError] = []
    stack: list[tuple[Sequence_, bool]] = [(item, True) for item in paths.items]
    while stack and len(errors) < 10:
        sequence, at_start = stack.pop()
        for k, unit in enumerate(sequence):
            first = at_start and k == 0
            if isinstance(unit, Group):
                stack += [(alternative, first) for alternative in unit.alternatives]
            elif first and unit.role is not None:
                errors.append(
                    FlsysSyntaxError(
                        f"a path starts with its seed face's number, not '{unit.role}'",
                        paths.where.span(unit.offset, unit.length),
                        "e.g. 3/top/sides.1: seed face 3's top's side 1",
                    )
                )
            elif not first and unit.role is None:
                errors.append(
                    FlsysSyntaxError(
                        "only a path's first step is a seed face number; the rest are roles",
                        paths.where.span(unit.offset, unit.length),
                        "e.g. 3/top/sides.1 (a role index follows its role: sides.1)",
                    )
                )
    return errors


def atoms(paths: PathList) -> list[Atom]:
    """Every atom of the list (for the checker: roles and seed indices to look up)."""
    found: list[Atom] = []
    stack: list[Atom | Group] = [unit for item in paths.items for unit in item]
    while stack:
        unit = stack.pop()
        if isinstance(unit, Group):
            stack += [u for alternative in unit.alternatives for u in alternative]
        else:
            found.append(unit)
    return found


def _measure(units: Sequence_, memo: dict[int, tuple[int, int, int]]) -> tuple[int, int, int]:
    """(paths, characters of all of them, most segments of one) a sequence expands to."""
    count, characters, segments = 1, 0, 0
    for k, unit in enumerate(units):
        if isinstance(unit, Group):
            key = id(unit)
            if key not in memo:
                parts = [_measure(a, memo) for a in unit.alternatives]
                memo[key] = (
                    sum(p[0] for p in parts),
                    sum(p[1] for p in parts),
                    max(p[2] for p in parts),
                )
            c, chars, depth = memo[key]
        else:
            texts = unit.count
            width = len(str(unit.high)) if unit.role is None else len(unit.role) + 24
            c, chars, depth = texts, texts * width, 1
        characters = characters * c + chars * count + (count * c if k else 0)  # '/' joins
        count *= c
        segments += depth
        if count > MAX_PAINT_PATHS or characters > MAX_PATH_CHARACTERS:
            return count, characters, segments
    return count, characters, segments


def measure(paths: PathList) -> tuple[int, int, int]:
    """(paths, an upper bound on their characters, most segments in one) the list stands for:
    measured before anything is expanded."""
    memo: dict[int, tuple[int, int, int]] = {}
    count = characters = segments = 0
    for item in paths.items:
        c, chars, depth = _measure(item, memo)
        count, characters, segments = count + c, characters + chars, max(segments, depth)
        if count > MAX_PAINT_PATHS or characters > MAX_PATH_CHARACTERS:
            break
    return count, characters, segments


def _expand(units: Sequence_) -> list[str]:
    out = [""]
    for k, unit in enumerate(units):
        if isinstance(unit, Group):
            texts = [t for alternative in unit.alternatives for t in _expand(alternative)]
        else:
            texts = unit.texts()
        join = "/" if k else ""
        out = [f"{head}{join}{text}" for head in out for text in texts]
    return out


def expand(paths: PathList) -> list[str]:
    """Every path the list names, canonical, as written (call `measure` first: this builds
    them all)."""
    return [text for item in paths.items for text in _expand(item)]


def canonical(texts: Iterable[str]) -> tuple[str, ...]:
    """Paths as the IR keeps them: each once, sorted, so equal sets compare equal."""
    return tuple(sorted(set(texts)))


# -- reading canonical paths back ---------------------------------------------------------


_SINGLE = re.compile(r"[0-9]{1,10}(?:/[A-Za-z_][A-Za-z0-9_]*(?:\.[0-9]{1,10}){0,2})*")
_NOT_CANONICAL = re.compile(r"\.0|^0[0-9]")  # a `.0` or a leading zero: written out again


def single(path: str) -> str | None:
    """`path` canonical when it names one face (no ranges or braces: what `face_paths`
    gives), else None; each number at most MAX_PATH_NUMBER, at most MAX_PATH_SEGMENTS
    segments."""
    if not _SINGLE.fullmatch(path) or path.count("/") > MAX_PATH_SEGMENTS:
        return None
    if any(int(n) > MAX_PATH_NUMBER for n in re.findall(r"[0-9]+", path) if len(n) == 10):
        return None
    if not _NOT_CANONICAL.search(path):
        return path
    seed, segments = split(path)
    return "/".join([str(seed), *(segment_text(*segment) for segment in segments)])


def split(path: str) -> tuple[int, tuple[tuple[str, int, int], ...]]:
    """A canonical path's seed index and (role, index, rank) segments."""
    parts = path.split("/")
    segments = []
    for part in parts[1:]:
        role, *numbers = part.split(".")
        index = int(numbers[0]) if numbers else 0
        rank = int(numbers[1]) if len(numbers) > 1 else 0
        segments.append((role, index, rank))
    return int(parts[0]), tuple(segments)


# -- writing many paths briefly -----------------------------------------------------------


def _step_key(step: str) -> tuple[str | None, int, int]:
    if step[:1].isdigit():
        return None, int(step), 0
    role, *numbers = step.split(".")
    return role, int(numbers[0]) if numbers else 0, int(numbers[1]) if len(numbers) > 1 else 0


def _runs(numbers: list[int]) -> list[tuple[int, int]]:
    """Sorted distinct numbers as (low, high) runs of consecutive ones."""
    runs: list[tuple[int, int]] = []
    for n in numbers:
        if runs and n == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], n)
        else:
            runs.append((n, n))
    return runs


def _number_text(low: int, high: int) -> str:
    return str(low) if low == high else f"{low}-{high}"


def _atom_text(role: str | None, low: int, high: int, rank: int) -> str:
    numbers = _number_text(low, high)
    if role is None:
        return numbers
    if rank:
        return f"{role}.{numbers}.{rank}"
    return role if numbers == "0" else f"{role}.{numbers}"


def _group_text(entries: list[str]) -> str:
    return entries[0] if len(entries) == 1 else "{" + ", ".join(entries) + "}"


def compact(paths: Iterable[str]) -> list[str]:
    """Items that name exactly `paths` (canonical texts), few and short: a common prefix is
    written once with braces for what follows it, and steps that differ only by a run of
    consecutive numbers, with the same rest, become one range (`0-5/top/sides.0-3`)."""
    trie: dict = {}
    END = ""  # a path ends at this node
    for path in paths:
        node = trie
        for step in path.split("/"):
            node = node.setdefault(step, {})
        node[END] = {}
    # Depth-first, iteratively: each node's entries once all its children's are known.
    entries_of: dict[int, list[str]] = {}
    stack: list[tuple[dict, bool]] = [(trie, False)]
    while stack:
        node, visited = stack.pop()
        if not visited:
            stack.append((node, True))
            stack += [(child, False) for step, child in node.items() if step != END]
            continue
        by_rest: dict[tuple[str | None, int, tuple[str, ...]], list[int]] = {}
        ends: dict[tuple[str | None, int], list[int]] = {}
        for step, child in node.items():
            if step == END:
                continue
            role, number, rank = _step_key(step)
            rest = entries_of.pop(id(child))
            if END in child:
                ends.setdefault((role, rank), []).append(number)
            if rest:
                by_rest.setdefault((role, rank, tuple(rest)), []).append(number)
        entries: list[tuple[tuple[str, int, int, int], str]] = []  # (order, text)
        for (role, rank), numbers in ends.items():
            for lo, hi in _runs(sorted(numbers)):
                entries.append(((role or "", lo, rank, 0), _atom_text(role, lo, hi, rank)))
        for (role, rank, rest), numbers in by_rest.items():
            tail = "/" + _group_text(list(rest))
            for lo, hi in _runs(sorted(numbers)):
                entries.append(((role or "", lo, rank, 1), _atom_text(role, lo, hi, rank) + tail))
        entries_of[id(node)] = [text for _, text in sorted(entries)]
    return entries_of[id(trie)]


def wrapped(head: str, items: Sequence[str], width: int = 96, indent: str = "    ") -> list[str]:
    """`head` then the items separated by ', ', as lines of at most about `width` characters:
    a line breaks after a comma, and an item too long for a line breaks after its braces'
    '{' and commas (continuation lines indented, so no line starts a statement)."""
    lines: list[str] = []
    line = head
    for k, item in enumerate(items):
        text = item + ("," if k < len(items) - 1 else "")
        gap = " " if line.strip() else ""
        if len(line) + len(gap) + len(text) <= width:
            line += gap + text
            continue
        room = width - len(line) - len(gap)
        pieces = _broken(text, width - len(indent), room)
        if pieces[0] and room > 0:
            lines.append(line + gap + pieces[0])
        elif line.strip():
            lines += [line] + ([indent + pieces[0]] if pieces[0] else [])
        lines += [indent + piece for piece in pieces[1:-1]]
        line = indent + pieces[-1] if len(pieces) > 1 else indent
    if line.strip():
        lines.append(line)
    return lines


def _broken(text: str, width: int, first: int) -> list[str]:
    """`text` cut after commas and opening braces into pieces of about `width` characters,
    the first of about `first` (it may be "", when no cut fits there)."""
    pieces: list[str] = []
    start, room = 0, first
    while len(text) - start > room:
        cut = max(text.rfind(", ", start, start + room), text.rfind("{", start, start + room))
        if cut < start:  # no place to break within the room
            if not pieces and room < width:
                pieces.append("")  # start on the next line instead
                room = width
                continue
            after = [p for p in (text.find(", ", start + room), text.find("{", start + room))]
            after = [p for p in after if p >= 0]
            if not after:
                break
            cut = min(after)
        end = cut + (2 if text.startswith(", ", cut) else 1)
        pieces.append(text[start:end].rstrip())
        start, room = end, width
    pieces.append(text[start:])
    return pieces
