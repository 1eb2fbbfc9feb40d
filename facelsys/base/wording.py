"""How counts read in messages: '1 edge', '2 edges', '25,656 pairs'."""

from __future__ import annotations


def plural(count: int, one: str, many: str | None = None) -> str:
    """`count` and the noun that goes with it (`many` where adding 's' is wrong)."""
    return f"{count:,} {one if count == 1 else many or one + 's'}"
