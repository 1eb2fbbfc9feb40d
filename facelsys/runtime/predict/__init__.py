"""Face-count prediction before any geometry, from the rules and the painted seed, and the face
budget checked against it.

The parts: `counts` (what is counted: groups of faces, the rows a prediction answers),
`counting` (the census walk of one rules pass or one scheme step), `simulation` (the real run
on the seed, for what the census cannot follow exactly), `prediction` (generations 0..N, the
census and the real run together) and `budget` (whether a run fits its face budget).
"""

from facelsys.runtime.predict.budget import budget_error, check_budget
from facelsys.runtime.predict.counts import GenerationCounts, Prediction
from facelsys.runtime.predict.prediction import SIMULATE_FACES, predict, scheme_steps

__all__ = [
    "SIMULATE_FACES",
    "GenerationCounts",
    "Prediction",
    "budget_error",
    "check_budget",
    "predict",
    "scheme_steps",
]
