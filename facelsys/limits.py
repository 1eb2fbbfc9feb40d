"""The bounds every front end applies before it builds anything, in one place.

A rule file, a flag or a notebook call can ask for any number; these keep an absurd one from
becoming a hang or an allocation the machine cannot make. Each is far above what a real shape
needs; the face budget (`--max-faces`, `max_faces=`) is the bound users meet and raise.
"""

from __future__ import annotations

# Faces a run may reach unless told otherwise: sized so a run fits in memory here (24 GiB),
# about 1 KB of peak memory per output face.
DEFAULT_MAX_FACES = 20_000_000
# Generations a run may ask for (`generations N`, `-n N`): a program that grows doubles its
# faces at least every few generations and meets the face budget long before; one that does
# not grow must still end (a static program asked for 1e9 generations ran for ever).
MAX_GENERATIONS = 1000
# Repeats of one global step (`catmull_clark times N`).
MAX_TIMES = 1000
# Faces a built-in seed shape may have (`seed torus(100000, 100000)` asked numpy for 74.5 GiB).
MAX_SEED_FACES = 100_000_000
