"""`facelsys fuzz`: property-based testing of a user's own rule file.

Hypothesis draws the file's declared `param` values (within their ranges), the random seed
and the generation count (from 1 up to the most the face budget allows by the prediction, at
most MAX_GENERATIONS), runs the program, and calls the result a failure when it is not a valid
mesh, not printable (any finding of the printability report) or the run stops with an error
(e.g. a clamped extrusion that cannot clear). Hypothesis then shrinks the failure to a minimal
case — fewest generations, simplest values — printed as a `facelsys run` command that fails the
same way (`--strict`). The search is derandomized: the same file and flags give the same case.

Hypothesis itself searches one case at a time. With `jobs` N > 1 (or a Dask `scheduler`),
N independent searches run at once on the sweep's engine (facelsys.sweep.engine), each trying
a share of the examples: search 0 is the derandomized search of one job, search k > 0 draws
from the seed k, so the result is the same for the same N. Each shrinks its own failure, and
the one kept has the fewest generations (then the lowest search number). So N jobs try as
many cases as one in about 1/N of the time, over N different paths through the space; it is
not the one search of `jobs=1` made faster. The searches carry the rule file and what it
reads (facelsys.sweep.bundle), so cluster workers need no shared disk.
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from hypothesis import HealthCheck, Phase, assume, given, seed, settings
from hypothesis import strategies as st
from hypothesis.errors import Unsatisfiable

from facelsys.base.errors import BudgetError, FacelsysError
from facelsys.core.printability import printability
from facelsys.core.validate import validate
from facelsys.driver import prepare

if TYPE_CHECKING:
    from facelsys.sweep.bundle import Bundle

MAX_GENERATIONS = 12
DEFAULT_MAX_FACES = 200_000


@dataclass(frozen=True)
class Case:
    """One run of the file: param values, random seed, generations."""

    defines: tuple[tuple[str, float], ...]
    seed: int
    generations: int


@dataclass(frozen=True)
class FuzzResult:
    """The minimal failing case and what was wrong with it (None: no failure found)."""

    examples: int
    case: Case | None = None
    problem: str = ""

    def command(self, path: Path, min_feature: float | None, units: str) -> str:
        """A ready-to-run `facelsys run` line that fails as the case did."""
        assert self.case is not None
        words = ["facelsys", "run", str(path), "-n", str(self.case.generations)]
        words += ["--seed", str(self.case.seed)]
        for name, value in self.case.defines:
            words += ["-D", f"{name}={value!r}"]
        if min_feature is not None:
            words += ["--min-feature", repr(min_feature)]
        if units != "mm":
            words += ["--units", units]
        words += ["--strict", "-o", "fuzz-case.ply"]
        return shlex.join(words)


class _Failure(Exception):
    def __init__(self, case: Case, problem: str) -> None:
        super().__init__(problem)
        self.case, self.problem = case, problem


def fuzz(
    path: str | Path,
    examples: int = 100,
    max_faces: int = DEFAULT_MAX_FACES,
    min_feature: float | None = None,
    units: str = "mm",
    jobs: int = 1,
    scheduler: str | None = None,
) -> FuzzResult:
    """Search `examples` cases of the rule file at `path` for a failure (see module), in
    `jobs` searches at once (on the Dask cluster at `scheduler` if given); a BudgetError when
    its first generation is over `max_faces` already, or every case is."""
    path = Path(path)
    if not 1 <= jobs <= MAX_SEARCHES:
        raise ValueError(f"--jobs {jobs}: need 1 to {MAX_SEARCHES}")
    if jobs == 1 and scheduler is None:
        return _search(path, examples, max_faces, min_feature, units)
    from facelsys.sweep.bundle import bundle_of  # lazy: the engine only for parallel searches
    from facelsys.sweep.engine import Crashed, Engine, run_tasks  # lazy: idem

    plan = prepare(path, generations=1, max_faces=max_faces, knob="--max-faces")
    bundle = bundle_of(path, plan.compiled)
    share = -(-examples // jobs)
    searches = [Search(bundle, share, max_faces, min_feature, units, k) for k in range(jobs)]
    found: list[tuple[int, int, FuzzResult]] = []
    tried, unsatisfiable = 0, 0
    for search, result in run_tasks(run_search, searches, Engine(jobs, scheduler)):
        if isinstance(result, Crashed):
            raise ValueError(f"fuzz search {search.index} stopped: {result.message}")
        if result is None:
            unsatisfiable += 1
            continue
        tried += result.examples
        if result.case is not None:
            found.append((result.case.generations, search.index, result))
    if unsatisfiable == jobs:
        raise _over_budget(path, max_faces)
    if not found:
        return FuzzResult(tried)
    best = min(found, key=lambda item: item[:2])[2]
    return FuzzResult(tried, best.case, best.problem)


# Parallel searches at most (each a process, or a task on a cluster).
MAX_SEARCHES = 256


@dataclass(frozen=True)
class Search:
    """One of a parallel fuzz's searches, as a worker gets it."""

    bundle: Bundle
    examples: int
    max_faces: int
    min_feature: float | None
    units: str
    index: int


def run_search(search: Search) -> FuzzResult | None:
    """A search on a worker, on its copy of the rule file (None: every case it drew was over
    the budget); its problem named with the client's file names."""
    from facelsys.sweep.bundle import materialized  # lazy: on a worker

    local = materialized(search.bundle)
    try:
        result = _search(
            local, search.examples, search.max_faces, search.min_feature, search.units, search.index
        )
    except BudgetError:
        return None
    return FuzzResult(result.examples, result.case, search.bundle.restore(result.problem, local))


def _over_budget(path: Path, max_faces: int) -> BudgetError:
    return BudgetError(
        f"no case of {path.name} fits the budget of {max_faces:,} faces (--max-faces raises it)"
    )


def _search(
    path: Path,
    examples: int,
    max_faces: int,
    min_feature: float | None,
    units: str,
    index: int = 0,
) -> FuzzResult:
    """One Hypothesis search: derandomized for `index` 0, else drawn from the seed `index`."""
    plan = prepare(path, generations=1, max_faces=max_faces, knob="--max-faces")
    program = plan.program
    prediction = plan.prediction(MAX_GENERATIONS, max_faces)
    most = 1  # the last generation before the first one over the budget
    for row in prediction.rows:
        if row.faces_max > max_faces:
            break
        most = max(most, row.generation)
    ranged = [p for p in program.params if p.low is not None and p.high is not None]
    cases = st.builds(
        Case,
        st.tuples(*[st.tuples(st.just(p.name), _values(p.low, p.high)) for p in ranged]),
        st.integers(0, 2**31 - 1),
        st.integers(1, min(most, MAX_GENERATIONS)),
    )

    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        derandomize=index == 0,
        suppress_health_check=list(HealthCheck),
        phases=[Phase.explicit, Phase.generate, Phase.shrink],
    )
    @given(cases)
    def probe(case: Case) -> None:
        problem = _problem(path, case, max_faces, min_feature, units)
        assume(problem != "over budget")
        if problem:
            raise _Failure(case, problem)

    if index:
        probe = seed(index)(probe)
    try:
        probe()
    except _Failure as found:
        return FuzzResult(examples, found.case, found.problem)
    except Unsatisfiable:  # every case drawn was over the budget
        raise _over_budget(path, max_faces) from None
    return FuzzResult(examples)


def _values(low: float, high: float):
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


def _problem(path: Path, case: Case, max_faces: int, min_feature: float | None, units: str) -> str:
    """What is wrong with the case's result ('' when nothing; 'over budget' when skipped)."""
    try:
        plan = prepare(path, dict(case.defines), case.seed, case.generations, max_faces)
        mesh = plan.built()
    except BudgetError:
        return "over budget"
    except (FacelsysError, ValueError) as error:
        return f"the run stops: {error}"
    report = validate(mesh)
    if not report.ok:
        return f"not a valid mesh: {report.summary()}"
    sources = [r.source for r in plan.program.rules]
    printable = printability(mesh, min_feature, units, sources, verdict=True)
    # fuzz checks strictly: a note (bent faces) is a finding too
    if printable.flawless:
        return ""
    return f"not printable: {printable.findings[0].message}"
