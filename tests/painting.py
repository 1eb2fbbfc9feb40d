"""PrusaSlicer's multi-material painting as its TriangleSelector reads it, for the 3MF tests
(tests/test_io.py, tests/test_prusaslicer.py): an independent decoder of what the writer
encodes."""

from __future__ import annotations

CORE_3MF = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
SLIC3RPE = "http://schemas.slic3r.org/3mf/2017/06"


def paint_label(code: str | None) -> int | None:
    """The label (extruder - 1) of a whole triangle's `slic3rpe:mmu_segmentation`, None when
    unpainted: nibbles from the last; a leaf is 2 zero bits then 2 bits of state, state 3
    meaning the state less 3 is in the next nibble."""
    if code is None:
        return None
    nibbles = [int(c, 16) for c in reversed(code)]
    assert nibbles[0] & 0b11 == 0, "a split triangle"
    state = nibbles[0] >> 2
    if state == 3:
        assert len(nibbles) == 2
        state = 3 + nibbles[1]
    else:
        assert len(nibbles) == 1
    return state - 1
