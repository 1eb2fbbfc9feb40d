"""Whether a run fits its face budget, asked of the prediction before anything is built."""

from __future__ import annotations

from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir
from facelsys.runtime.predict.counts import Prediction
from facelsys.runtime.predict.prediction import predict


def check_budget(
    program: ir.Program,
    seed: PolyMesh,
    generations: int,
    max_faces: int,
    knob: str = "--max-faces",
) -> str | None:
    """A message when the prediction says the run would exceed `max_faces`, else None;
    `knob` is how the caller raises the budget."""
    prediction = predict(program, seed, generations, max_faces=max_faces)
    return budget_error(prediction, max_faces, knob)


def budget_error(prediction: Prediction, max_faces: int, knob: str = "--max-faces") -> str | None:
    """A message when `prediction` has a generation over `max_faces`, else None."""
    for row in prediction.rows:
        if not prediction.bounded and row.faces_max > max_faces:
            return (
                f"generation {row.generation} could have about {row.faces_max:,.0f} faces (an "
                "estimate, not a bound: the prediction estimates degrees or labels on the way), "
                f"over the budget of {max_faces:,} ({knob} raises it)"
            )
        if row.faces_max > max_faces:
            growth = sorted(row.per_label.items(), key=lambda kv: -kv[1])[:3]
            biggest = ", ".join(f"{name} ({count:,.0f})" for name, count in growth)
            if row.faces_max > row.faces and prediction.expected_known:
                # Random choices or undecided guards: the bound takes the largest branch.
                return (
                    f"generation {row.generation} could have up to {row.faces_max:,.0f} faces "
                    f"(expected about {row.faces:,.0f}; the bound takes the largest alternative "
                    f"of every random choice and guard), over the budget of {max_faces:,} "
                    f"({knob} raises it); the largest labels, expected: {biggest}"
                )
            return (
                f"generation {row.generation} would have up to {row.faces_max:,.0f} faces, over "
                f"the budget of {max_faces:,} ({knob} raises it); the largest labels: {biggest}"
            )
    if prediction.unpredicted:
        return f"{prediction.unpredicted}: refused before anything is built"
    return None
