"""The label table: face labels are small integers; this names them and gives their colours.

A label is the paper's face colour: every face of a label is rewritten by the same rule. The mesh
stores `face_label` as int32 ids into a `LabelTable`, which exporters read for material names and
display colours.

A parametric label may declare `Shades` (a palette or a ramp, `facelsys.base.colours`): its
faces then take a colour each by their first label argument (the `label_args` attribute), so
the per-index groups S(0), S(1), ... of the paper's modulus regrouping show. `face_colors`
gives every face its colour; `split_shades` makes each colour of a shaded label a label of its
own (`S.0`, `S.1`, ...), which is how files that colour by label (materials, extruders) carry
them. A table without shades colours by label alone, as it always has.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from facelsys.base.colours import RAMP_STEPS, Shades

# Face attribute: (F, arity) the label argument values of every face (`S(2)`: 2).
LABEL_ARGS = "label_args"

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
    """Names and sRGB colours of labels; label id `k` is `names[k]`. `shades`: per label, the
    palette or ramp its faces take by their first argument (None: its colour alone); empty
    when no label has one."""

    names: tuple[str, ...]
    colors: tuple[tuple[int, int, int], ...]
    shades: tuple[Shades | None, ...] = field(default=())

    def __post_init__(self) -> None:
        if not any(self.shades):  # no label has shades: the table of old, equal to it
            object.__setattr__(self, "shades", ())
        elif len(self.shades) != len(self.names):
            raise ValueError("a label table's shades need one entry (or None) per name")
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
        cls,
        names: Iterable[str],
        colors: Sequence[tuple[int, int, int] | None] | None = None,
        shades: Sequence[Shades | None] | None = None,
    ) -> LabelTable:
        """A table for `names`; missing colours come from the palette (a label with shades
        and no colour of its own shows its first shade where one colour is needed)."""
        names = tuple(names)
        given = list(colors) if colors is not None else [None] * len(names)
        shaded = tuple(shades) if shades is not None else ()
        resolved = tuple(
            tuple(int(c) for c in color)
            if color is not None
            else shaded[i].colors[0]
            if shaded and shaded[i] is not None
            else default_color(i)
            for i, color in enumerate(given)
        )
        return cls(names, resolved, shaded)  # type: ignore[arg-type]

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
        shades = (*self.shades, None) if self.shades else ()
        return LabelTable((*self.names, name), (*self.colors, color), shades)

    def shades_of(self, label: int) -> Shades | None:
        """The palette or ramp of label id `label`, or None."""
        return self.shades[label] if self.shades else None


def first_argument(face_attrs: Mapping[str, np.ndarray], n_faces: int) -> np.ndarray:
    """(F,) every face's first label argument, what its shade is picked by (0 where the
    mesh carries none: a file's faces, a label without parameters)."""
    args = face_attrs.get(LABEL_ARGS)
    if args is None or args.ndim != 2 or args.shape[1] == 0:
        return np.zeros(n_faces)
    return np.nan_to_num(np.asarray(args[:, 0], dtype=np.float64))


def shade_colors(shades: Shades) -> np.ndarray:
    """(count, 3) uint8: a palette's colours, or a ramp's `RAMP_STEPS` colours from its first
    colour to its last, linear in sRGB through the ones between."""
    stops = np.asarray(shades.colors, dtype=np.float64)
    if not shades.ramp:
        return stops.astype(np.uint8)
    along = np.linspace(0.0, len(stops) - 1, RAMP_STEPS)
    low = np.minimum(np.floor(along).astype(np.int64), len(stops) - 2)
    part = (along - low)[:, None]
    mixed = (1.0 - part) * stops[low] + part * stops[low + 1]
    return np.floor(mixed + 0.5).astype(np.uint8)


def shade_indices(labels: LabelTable, face_label: np.ndarray, first: np.ndarray) -> np.ndarray:
    """(F,) the shade of every face: of a palette of m colours, floor(k) mod m; of a ramp,
    its step along the range (the declared one, else the least to the greatest k among that
    label's faces here); 0 for labels without shades."""
    shade = np.zeros(len(face_label), dtype=np.int64)
    for label, shades in enumerate(labels.shades):
        if shades is None:
            continue
        faces = np.flatnonzero(face_label == label)
        if not len(faces):
            continue
        k = first[faces]
        if not shades.ramp:
            shade[faces] = np.mod(np.floor(k), len(shades.colors)).astype(np.int64)
            continue
        low = float(k.min()) if shades.low is None else shades.low
        high = float(k.max()) if shades.high is None else shades.high
        along = np.clip((k - low) / (high - low), 0.0, 1.0) if high > low else np.zeros(len(k))
        shade[faces] = np.floor(along * (RAMP_STEPS - 1) + 0.5).astype(np.int64)
    return shade


def face_colors(labels: LabelTable, face_label: np.ndarray, first: np.ndarray) -> np.ndarray:
    """(F, 3) uint8 sRGB colour of every face: its label's, or for a label with shades the
    shade its first argument `first` picks."""
    colors = labels.color_array()[face_label]
    if not labels.shades:
        return colors
    shade = shade_indices(labels, face_label, first)
    for label, shades in enumerate(labels.shades):
        if shades is not None:
            faces = face_label == label
            colors[faces] = shade_colors(shades)[shade[faces]]
    return colors


def split_shades(
    labels: LabelTable, face_label: np.ndarray, first: np.ndarray
) -> tuple[np.ndarray, LabelTable]:
    """(face labels, table) where every shade a label's faces take is a label of its own,
    named `S.0`, `S.1`, ... by the shade's number and coloured by it, in label order, then
    shade order (a shaded label without faces keeps one entry, its own); labels without
    shades are as they were. For files that colour by label: one material or extruder per
    colour, at most `MAX_SHADES` per label. A table without shades comes back unchanged."""
    if not labels.shades:
        return face_label, labels
    shade = shade_indices(labels, face_label, first)
    names: list[str] = []
    colors: list[tuple[int, int, int]] = []
    new_id = np.zeros((len(labels), max(s.count for s in labels.shades if s) + 1), np.int32)
    taken = set(labels.names)
    for label, (name, color) in enumerate(zip(labels.names, labels.colors, strict=True)):
        shades = labels.shades[label]
        used = np.unique(shade[face_label == label]) if shades is not None else ()
        if shades is None or not len(used):
            new_id[label, :] = len(names)
            names.append(name)
            colors.append(color)
            continue
        table = shade_colors(shades)
        for s in used.tolist():
            new_id[label, s] = len(names)
            names.append(_unique(f"{name}.{s}", taken))
            colors.append(tuple(int(c) for c in table[s]))  # type: ignore[arg-type]
    return new_id[face_label, shade].astype(np.int32), LabelTable(tuple(names), tuple(colors))


def _unique(name: str, taken: set[str]) -> str:
    """`name`, or `name_2`, `name_3`, ... when a label of the table already has it."""
    found, k = name, 1
    while found in taken:
        k += 1
        found = f"{name}_{k}"
    taken.add(found)
    return found
