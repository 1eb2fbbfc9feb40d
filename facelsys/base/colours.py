"""Colours as rule files and mesh files write them: `#rrggbb`, and the palettes and ramps a
parametric label may declare (`Shades`: plain data, which the IR holds and the label table
carries to every picture and file)."""

from __future__ import annotations

import re
from dataclasses import dataclass


def parse_hex_color(text: str) -> tuple[int, int, int]:
    """`#rrggbb` (or `rrggbb`) to an (r, g, b) tuple of 0..255."""
    digits = text[1:] if text.startswith("#") else text
    if not re.fullmatch(r"[0-9a-fA-F]{6}", digits):
        raise ValueError(f"colour {text!r} is not of the form #rrggbb")
    return (int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))


MAX_SHADES = 64  # colours of one palette or ramp: each is a material (an extruder) on export
RAMP_STEPS = 16  # a ramp's faces take one of this many evenly spaced colours along it


@dataclass(frozen=True)
class Shades:
    """The colours a parametric label's faces take by its first argument k, declared with
    the label: a palette (`label S(k) [#a, #b, #c]`: a face takes colour floor(k) mod 3, so
    per-index groups S(0), S(1), ... cycle through it) or, with `ramp`, a ramp through the
    colours in order (`label S(k) #a .. #b`, optionally `in low .. high`: k at low or below
    takes the first, at high or above the last; without a range, the least and the greatest
    k among the label's faces in the mesh shown), in `RAMP_STEPS` evenly spaced steps, so
    one label is at most `MAX_SHADES` materials in a file."""

    colors: tuple[tuple[int, int, int], ...]
    ramp: bool = False
    low: float | None = None
    high: float | None = None

    def __post_init__(self) -> None:
        if not 1 <= len(self.colors) <= MAX_SHADES or (self.ramp and len(self.colors) < 2):
            raise ValueError(
                f"a palette takes 1 to {MAX_SHADES} colours, a ramp 2 to {MAX_SHADES}, "
                f"got {len(self.colors)}"
            )
        if (self.low is None) != (self.high is None) or (
            self.low is not None and self.high is not None and not self.low < self.high
        ):
            raise ValueError(f"a ramp's range needs low < high, got {self.low}..{self.high}")

    @property
    def count(self) -> int:
        """How many colours its faces can take: the palette's, or the ramp's steps."""
        return RAMP_STEPS if self.ramp else len(self.colors)
