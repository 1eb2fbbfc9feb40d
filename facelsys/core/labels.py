"""The label table: face labels are small integers; this names them and gives their colours.

A label is the paper's face colour: every face of a label is rewritten by the same rule. The mesh
stores `face_label` as int32 ids into a `LabelTable`, which exporters read for material names and
display colours.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

# A qualitative palette (Tableau 10 order) used for labels declared without a colour.
_PALETTE = (
    (0x4E, 0x79, 0xA7),
    (0xF2, 0x8E, 0x2B),
    (0xE1, 0x57, 0x59),
    (0x76, 0xB7, 0xB2),
    (0x59, 0xA1, 0x4F),
    (0xED, 0xC9, 0x48),
    (0xB0, 0x7A, 0xA1),
    (0xFF, 0x9D, 0xA7),
    (0x9C, 0x75, 0x5F),
    (0xBA, 0xB0, 0xAC),
)

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


def default_color(index: int) -> tuple[int, int, int]:
    """The palette colour for the `index`-th label, cycling."""
    return _PALETTE[index % len(_PALETTE)]


def sanitize_label_name(text: str) -> str:
    """A usable label name from a material or group name found in a file."""
    cleaned = re.sub(r"[^A-Za-z0-9_.\-]", "_", text.strip()) or "L"
    return cleaned if _NAME.match(cleaned) else f"L_{cleaned}"


@dataclass(frozen=True)
class LabelTable:
    """Names and sRGB colours of labels; label id `k` is `names[k]`."""

    names: tuple[str, ...]
    colors: tuple[tuple[int, int, int], ...]

    def __post_init__(self) -> None:
        if len(self.names) != len(self.colors):
            raise ValueError("a label table needs one colour per name")
        for name in self.names:
            if not _NAME.match(name):
                raise ValueError(
                    f"label name {name!r} must start with a letter or _ and hold only letters, "
                    "digits, _ . -"
                )
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"label names must be unique, got {self.names}")
        for color in self.colors:
            if len(color) != 3 or not all(0 <= c <= 255 for c in color):
                raise ValueError(f"label colour {color} is not three values in 0..255")

    @classmethod
    def from_names(
        cls, names: Iterable[str], colors: Sequence[tuple[int, int, int] | None] | None = None
    ) -> LabelTable:
        """A table for `names`; missing colours come from the palette."""
        names = tuple(names)
        given = list(colors) if colors is not None else [None] * len(names)
        resolved = tuple(
            tuple(int(c) for c in color) if color is not None else default_color(i)
            for i, color in enumerate(given)
        )
        return cls(names, resolved)  # type: ignore[arg-type]

    @classmethod
    def default(cls, count: int = 1) -> LabelTable:
        """`count` anonymous labels `L0, L1, ...` with palette colours."""
        return cls.from_names(f"L{i}" for i in range(count))

    def __len__(self) -> int:
        return len(self.names)

    def id(self, name: str) -> int:
        """The id of label `name`; KeyError if it is not in the table."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def color_array(self) -> np.ndarray:
        """Colours as an (L, 3) uint8 array, indexable by label id."""
        return np.asarray(self.colors, dtype=np.uint8).reshape(len(self.names), 3)

    def with_label(self, name: str, color: tuple[int, int, int] | None = None) -> LabelTable:
        """This table plus one label (returned as is when `name` is already present)."""
        if name in self.names:
            return self
        color = color if color is not None else default_color(len(self.names))
        return LabelTable((*self.names, name), (*self.colors, color))
