"""Undo and redo of the page's paints, each a rewrite of the rule file's painted block alone.

A paint from the page changes the painted block (facelsys/viewer/paint_lines.py) and nothing
else; its `Edit` keeps the block's text before and after. Undo puts the earlier text in place
of the block as it stands now, redo the later one, so whatever the user wrote elsewhere in the
file meanwhile stays as it is. An edit is taken back only while the block still reads as that
edit left it: a block changed by hand since is the user's, and undo refuses (`HistoryError`)
rather than overwrite it.

A paint that made the block also put a line ending and a blank line before it (a new block goes
at the end, after a blank line); undoing it takes those away again, so the file is as it was,
byte for byte. A paint that emptied the block took it out; undoing it puts it back where it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from facelsys.viewer.paint_lines import BEGIN, END, PaintBlockError, split_lines

MOST_EDITS = 200  # the oldest edits beyond this are forgotten
_BLANKS = " \t\f"  # the grammar's whitespace within a line, as paint_lines reads it


class HistoryError(ValueError):
    """Nothing to undo or redo, or the block changed since the edit (by hand)."""


def _bare(line: str) -> str:
    return line.rstrip("\r\n").strip(_BLANKS)


def block_span(text: str) -> tuple[int, int] | None:
    """Character offsets (start, end) of the painted block's lines in `text`, its end line's
    ending included; None when there is none (paint_lines finds the same block)."""
    offset, start = 0, None
    for line in split_lines(text):
        if start is None and _bare(line).startswith(BEGIN):
            start = offset
        elif start is not None and _bare(line).startswith(END):
            return start, offset + len(line)
        offset += len(line)
    if start is not None:
        raise PaintBlockError(f"the painted block has no line '{END}' ending it; add it back")
    return None


def block_text(text: str) -> str | None:
    span = block_span(text)
    return None if span is None else text[span[0] : span[1]]


@dataclass(frozen=True)
class Edit:
    """One paint's change of the block: its text `before` and `after` (None: no block), where
    it stood (`tail`: how many characters of the file came after it, so edits above it do
    not move it) and what the paint put before a new block (`gap`)."""

    before: str | None
    after: str | None
    tail: int
    gap: str = ""


def edit_of(before: str, after: str) -> Edit | None:
    """The edit that turned file text `before` into `after` (a paint), None when the block
    is the same."""
    old, new = block_span(before), block_span(after)
    old_text = None if old is None else before[old[0] : old[1]]
    new_text = None if new is None else after[new[0] : new[1]]
    if old_text == new_text:
        return None
    if old is None and new is not None:  # made at the end, after the gap
        prefix = after[: new[0]]
        gap = prefix[len(before) :] if prefix.startswith(before) else ""
        return Edit(None, new_text, len(after) - new[1], gap)
    if new is None:  # taken out: it stood where its text was
        return Edit(old_text, None, len(before) - old[1])
    return Edit(old_text, new_text, len(after) - new[1])


def _line_start(text: str, at: int) -> bool:
    if not 0 <= at <= len(text):
        return False
    return at == 0 or (
        text[at - 1] in "\r\n" and not (text[at - 1] == "\r" and text[at : at + 1] == "\n")
    )


def _appended(text: str, block: str) -> str:
    """`text` with `block` at its end as a paint adds a new one: after a line ending and a
    blank line (in the block's own line ending)."""
    first = split_lines(block)[0]
    newline = first[len(first.rstrip("\r\n")) :] or "\n"
    lines = split_lines(text)
    if lines and lines[-1] == lines[-1].rstrip("\r\n"):
        text += newline
    if lines and _bare(lines[-1]):
        text += newline
    return text + block


def rewritten(text: str, expected: str | None, target: str | None, edit: Edit) -> str:
    """`text` with its block, which must read `expected`, turned into `target` (None: taken
    out); every byte outside the block kept, but for the gap of a block the edit made."""
    span = block_span(text)
    now = None if span is None else text[span[0] : span[1]]
    if now != expected:
        raise HistoryError(
            "the painted block was changed in the file since (by hand?); undo and redo would "
            "overwrite that, so the page's history is cleared"
        )
    if span is not None and target is not None:
        return text[: span[0]] + target + text[span[1] :]
    if span is not None:  # taken out, with the gap the paint that made it put before it
        start = span[0]
        if edit.before is None and edit.gap and text[:start].endswith(edit.gap):
            start -= len(edit.gap)
        return text[:start] + text[span[1] :]
    if target is None:
        return text
    at = len(text) - edit.tail
    if edit.before is not None and _line_start(text, at):  # back where it was
        return text[:at] + target + text[at:]
    return _appended(text, target)


@dataclass
class History:
    """The page's paints, in order: `undo` and `redo` rewrite a file's text."""

    done: list[Edit] = field(default_factory=list)
    undone: list[Edit] = field(default_factory=list)

    def record(self, edit: Edit | None) -> None:
        if edit is None:
            return
        self.done.append(edit)
        del self.done[:-MOST_EDITS]
        self.undone.clear()

    def clear(self) -> None:
        self.done.clear()
        self.undone.clear()

    def undo(self, text: str) -> str:
        """`text` with the last paint taken back."""
        if not self.done:
            raise HistoryError("nothing to undo")
        edit = self.done[-1]
        try:
            out = rewritten(text, edit.after, edit.before, edit)
        except HistoryError:
            self.clear()
            raise
        self.undone.append(self.done.pop())
        return out

    def redo(self, text: str) -> str:
        """`text` with the last undone paint made again."""
        if not self.undone:
            raise HistoryError("nothing to redo")
        edit = self.undone[-1]
        try:
            out = rewritten(text, edit.before, edit.after, edit)
        except HistoryError:
            self.clear()
            raise
        self.done.append(self.undone.pop())
        return out
