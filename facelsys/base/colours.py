"""Colours as rule files and mesh files write them: `#rrggbb`."""

from __future__ import annotations

import re


def parse_hex_color(text: str) -> tuple[int, int, int]:
    """`#rrggbb` (or `rrggbb`) to an (r, g, b) tuple of 0..255."""
    digits = text[1:] if text.startswith("#") else text
    if not re.fullmatch(r"[0-9a-fA-F]{6}", digits):
        raise ValueError(f"colour {text!r} is not of the form #rrggbb")
    return (int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))
