"""The census walk: face counts through one rules pass or one global scheme step, before any
geometry.

A rules pass sends each group (label, label arguments, degree) through the first rule whose
guard holds; the operator's recipe says exactly which faces of which degree each role makes,
and the role's output says their labels. Deterministic programs get exact face, edge and
vertex counts; stochastic alternatives and random-start moduli give the expected count and a
bound that no run can exceed (per group, the most that any alternative, or any start of the
modulus, makes of it). Guards that read geometry or neighbours make the prediction inexact:
it says so and why.

Global schemes are counted from their census (`SchemeSpec.census`): faces by degree and, where
a scheme's faces depend on them, vertices by valence, which every scheme transforms in
closed form and a rules pass keeps when every face gains the same number of edges per corner.
Faces at old vertices and edges take the label of a face around them, which a census does not
follow when labels differ: then the counts are estimates and `Predictor.needs_topology` asks
for the real run (`simulation.RealRun`).

Work. What one parent face's operator makes (nested operators included) is worked out once
per (operator node, parent group, role place i and n, generation) and reused, so nesting costs
in proportion to the program's size, not to the faces it makes (15 levels of `sides:` make
4^15 faces per face). All of the counting together may do
`facelsys.base.limits.MAX_PREDICTION_WORK` units (a group of faces sent through a rule or a
scheme, a role face labelled); past it `TooMuchWork` stops the prediction.
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from dataclasses import dataclass
from functools import lru_cache

from facelsys.base.errors import FacelsysError
from facelsys.base.limits import MAX_PREDICTION_WORK
from facelsys.core.seeds import prism
from facelsys.lang import ir, semantics
from facelsys.lang.semantics import ExpressionError
from facelsys.ops import apply_operator, get_operator
from facelsys.ops.ring import RING, ring_order
from facelsys.runtime.predict.counts import Counts, Group
from facelsys.schemes import get_scheme


@dataclass(frozen=True)
class _Site:
    """Where values are computed, for a located error: what is evaluated ("rule at
    f.flsys:4"), in which generation (None: not known here), how many faces get there and
    of which label ("Tier(2)")."""

    text: str
    generation: int | None
    faces: float
    parent: str = ""


class TooMuchWork(Exception):
    """The counting went past `MAX_PREDICTION_WORK` units."""


class Predictor:
    def __init__(self, program: ir.Program):
        self.program = program
        self.notes: list[str] = []
        self.guessed = False
        self.needs_topology = False  # the census could not follow a scheme exactly
        self.estimated = False  # ... so degrees or labels are estimates: max faces no bound
        self.deterministic = deterministic(program)
        self.arity = max((label.arity for label in program.labels), default=0)
        self.rules_of: dict[int, list[ir.Rule]] = defaultdict(list)  # by label, in order
        for rule in program.rules:
            self.rules_of[rule.label].append(rule)
        self.work = 0  # units of counting done (see `spend`)
        # What one parent face's operator makes, by where it is applied (see `made`); for
        # one generation at a time.
        self.made_by: dict[tuple, Counts] = {}
        self.made_generation: float | None = None

    def spend(self, units: int) -> None:
        """Count `units` of work; `TooMuchWork` past the limit."""
        self.work += units
        if self.work > MAX_PREDICTION_WORK:
            raise TooMuchWork

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def name(self, group: Group) -> str:
        """A group's label as a program writes it: `Tier(2)`."""
        label, args, _ = group
        if label >= len(self.program.labels):
            return f"label {label}"  # one a seed mesh brought
        known = self.program.labels[label]
        values = ", ".join(f"{v:g}" for v in args[: known.arity])
        return f"{known.name}({values})" if known.arity else known.name

    def static(self, e: ir.Expr, env: dict) -> float | None:
        """Value of `e` from label args and the queries the prediction knows (gen, degree,
        i, n: `facelsys.lang.semantics`); None if it needs more; an `ExpressionError` when a
        part of it is not a finite real number (every part is evaluated, as the run does)."""
        return semantics.value(e, env, env["args"])

    def value(
        self, e: ir.Expr, env: dict, site: _Site, what: str, unknown: str | None = None
    ) -> float | None:
        """`static`, where a value that is not a finite real number is the run's error when
        the faces surely get there (a deterministic program counted exactly so far, and
        some faces at `site`), else a note and an unknown value (None; `unknown` is the
        note for a value that needs more than the prediction knows)."""
        try:
            value = self.static(e, env)
        except ExpressionError as error:
            where = f"{site.text}: {what}"
            if self.deterministic and not self.notes and site.faces > 0:
                when = "" if site.generation is None else f" in generation {site.generation}"
                shown = ", ".join(f"{k} = {env[k]:g}" for k in ("i", "n", "degree") if k in env)
                faces = f"{site.faces:,.0f} face{'s' if site.faces != 1 else ''}"
                when += f" for {faces}" + (f" of {site.parent}" if site.parent else "")
                when += f" ({shown})" if shown else ""
                raise error.at(where, when) from None
            self.note(
                f"{where} may not be a finite real number ({error.reason}): the run stops "
                "if a face gets there; counted as unknown"
            )
            return None
        if value is None and unknown is not None:
            self.note(unknown)
        return value

    def rules_pass(self, counts: Counts, generation: int, bound: bool) -> Counts:
        out = Counts(vertices=counts.vertices)
        gains: set[int | None] = set()
        made: dict[int, float] = defaultdict(float)  # valences of the new vertices
        self.spend(len(counts.groups))
        for (label, args, degree), count in counts.groups.items():
            env = {"args": args, "gen": float(generation), "degree": float(degree)}
            rule = self.choose(label, env, count)
            if bound:
                rules, kept = self.candidates(label, env, count)
            if rule is None:
                out.groups[(label, args, degree)] += count
                gains.add(0)
                continue
            if bound and (kept or len(rules) > 1 or len(rule.alternatives) > 1):
                # Each face takes one alternative of one rule whose guard may hold, or stays,
                # so per group the most that any of those makes of it bounds every outcome
                # (where a sum would count each face twice).
                most = Counts()
                if kept:
                    most.groups[(label, args, degree)] = count
                for candidate in rules:
                    for alternative in candidate.alternatives:
                        made_by = Counts()
                        parent = (label, args, degree)
                        site = _Site(f"rule at {candidate.source}", generation, 0.0)  # may not
                        self.apply(alternative.apply, parent, count, env, made_by, True, site)
                        for group, number in made_by.groups.items():
                            most.groups[group] = max(most.groups[group], number)
                        most.vertices = max(most.vertices, made_by.vertices)
                for group, number in most.groups.items():
                    out.groups[group] += number
                out.vertices += most.vertices
            else:
                for alternative in rule.alternatives:
                    share = alternative.weight / 100.0
                    parent = (label, args, degree)
                    site = _Site(
                        f"rule at {rule.source}", generation, count * share, self.name(parent)
                    )
                    self.apply(alternative.apply, parent, count * share, env, out, bound, site)
            valences = _patch_valences(rule.alternatives, degree) if count else (0, ())
            if bound and count and (kept or len(rules) > 1):
                # Which rule a face takes is open: so are the valences it leaves.
                possible = {_patch_valences(r.alternatives, degree) for r in rules}
                if len(possible | ({(0, ())} if kept else set())) > 1:
                    valences = (None, ())
            gains.add(valences[0])
            for k in valences[1]:
                made[k] += count
        if counts.valence is not None and len(gains) == 1 and None not in gains:
            # Every old corner gains the same number of edges: old valence k -> k (1 + gain).
            gain = gains.pop() or 0
            out.valence = defaultdict(float, made)
            for k, c in counts.valence.items():
                out.valence[k * (1 + gain)] += c
            out.valence = dict(out.valence)
        return out

    def scheme(
        self,
        counts: Counts,
        step: ir.Scheme,
        bound: bool = False,
        generation: int | None = None,
    ) -> Counts:
        """One application of a global scheme: its census, the roles labelled (for a bound,
        every label of a random-start modulus at every place)."""
        outputs = dict(step.outputs)
        place = f"scheme {step.name} at {step.source}"
        gen = {} if generation is None else {"gen": float(generation)}
        constants = {name: e.value for name, e in step.args if isinstance(e, ir.Const)}
        faces: dict[int, float] = defaultdict(float)
        for (_, _, n), count in counts.groups.items():
            faces[n] += count
        valence = counts.valence
        census = get_scheme(step.name).census
        if valence is None and census.made(constants, faces, None, 1.0) is None:
            self.note(
                f"scheme '{step.name}' makes faces at old vertices, whose valences the "
                "rules before it leave unknown; they are estimated from the mean valence "
                "(face totals stay exact for this step)"
            )
            self.needs_topology = self.estimated = True
            valence = _mean_valence(sum(n * c for n, c in faces.items()), counts.vertices)
        made = census.made(constants, dict(faces), valence, counts.vertices)
        assert made is not None
        if not made.exact_degrees:
            self.note(
                f"scheme '{step.name}': which faces gain corners depends on where the "
                "selected vertices are; face degrees after it are estimates (counts exact)"
            )
            self.needs_topology = self.estimated = True
        out = Counts(vertices=made.vertices, valence=made.valence)
        self.spend(len(counts.groups) + len(made.shared))
        for (label, args, n), count in counts.groups.items():
            self.spend(len(made.per_face.get(n, ())))
            for role, degree, per, i in made.per_face.get(n, ()):
                env = {"args": args, "i": float(i), "n": float(n), "degree": float(degree), **gen}
                site = _Site(
                    f"{place}, role '{role}'", generation, count * per, self.name((label, args, n))
                )
                for group, share in self.labels_of(
                    outputs.get(role), (label, args, n), degree, i, env, bound, site
                ):
                    out.groups[group] += count * per * share
        around = self.faces_around(counts)
        labels = {(label, args) for (label, args, _), _ in around}
        degrees = {n for (_, _, n), _ in around}
        for role, degree, number, i in made.shared:
            output = outputs.get(role)
            reads = _reads_parent(output)
            if ("label" in reads and len(labels) > 1) or ("n" in reads and len(degrees) > 1):
                self.note(
                    f"scheme '{step.name}': its '{role}' faces take the label of a face "
                    "around them, and the labels there differ; per-label counts are estimates "
                    "from the label shares (face counts exact)"
                )
                self.needs_topology = self.estimated = True
                parents = around
            else:  # every face around gives the same: one stands for all
                parents = around[:1] and [(around[0][0], 1.0)]
            for parent, part in parents:
                env = {
                    "args": parent[1],
                    "i": float(i),
                    "n": float(parent[2]),
                    "degree": float(degree),
                    **gen,
                }
                site = _Site(
                    f"{place}, role '{role}'", generation, number * part, self.name(parent)
                )
                for group, share in self.labels_of(output, parent, degree, i, env, bound, site):
                    out.groups[group] += number * part * share
        return out

    @staticmethod
    def faces_around(counts: Counts) -> list[tuple[Group, float]]:
        """Parents of faces made at old vertices and edges: the groups, each weighted by its
        share of the corners (exact when what the output reads is the same for all)."""
        total = sum(count * group[2] for group, count in counts.groups.items()) or 1.0
        return [(g, c * g[2] / total) for g, c in counts.groups.items() if c]

    def candidates(self, label: int, env: dict, count: float = 0.0) -> tuple[list[ir.Rule], bool]:
        """The rules a face of this group may take (guards that hold or cannot be decided,
        up to the first that surely holds), and whether it may be left as it is."""
        rules = []
        for rule in self.rules_of.get(label, ()):
            verdict = None if rule.guard is None else self.guard(rule, env, count)
            if rule.guard is None or verdict:
                return [*rules, rule], False
            if verdict is None:
                rules.append(rule)
        return rules, True

    def choose(self, label: int, env: dict, count: float = 0.0) -> ir.Rule | None:
        for rule in self.rules_of.get(label, ()):
            if rule.guard is None:
                return rule
            verdict = self.guard(rule, env, count)
            if verdict is None:
                self.note(
                    f"the guard of the rule at {rule.source} reads geometry, neighbours or rand()"
                )
                self.guessed = True  # counts as if it held: only the bound stays sound
                return rule
            if verdict:
                return rule
        return None

    def guard(self, rule: ir.Rule, env: dict, count: float) -> float | None:
        assert rule.guard is not None
        self.spend(1)
        parent = self.name((rule.label, env["args"], 0))
        site = _Site(f"rule at {rule.source}", int(env["gen"]), count, parent)
        return self.value(rule.guard, env, site, "its guard")

    def apply(
        self,
        apply: ir.Apply,
        parent: Group,
        count: float,
        env: dict,
        out: Counts,
        bound: bool = False,
        site: _Site | None = None,
    ) -> None:
        """Add what `apply` makes of `count` faces of `parent` to `out`: expected counts, or
        with `bound` the most any run can make. `site` names the rule, for errors."""
        made = self.made(apply, parent, count, env, bound, site or _Site("a rule", None, 0.0))
        for group, number in made.groups.items():
            out.groups[group] += count * number
        out.vertices += count * made.vertices

    def made(
        self, apply: ir.Apply, parent: Group, count: float, env: dict, bound: bool, site: _Site
    ) -> Counts:
        """What `apply` makes of one face of `parent` (nested operators included), worked
        out once per place: the operator node, the parent group, its i and n, the
        generation; `count` (the faces there) is only for a message."""
        generation = env.get("gen")
        if generation != self.made_generation:
            self.made_by.clear()
            self.made_generation = generation
        key = (id(apply), parent, env.get("i"), env.get("n"), generation, bound)
        key += (site.text, site.faces > 0)  # what an error there says, and if it stops
        known = self.made_by.get(key)
        if known is None:
            known = self.made_by[key] = self._made(apply, parent, count, env, bound, site)
        return known

    def _made(
        self, apply: ir.Apply, parent: Group, count: float, env: dict, bound: bool, site: _Site
    ) -> Counts:
        label, args, n = parent
        out = Counts()
        spec = get_operator(apply.operator)
        constants = {
            name: expr.value
            for name, expr in apply.args
            if isinstance(expr, ir.Const) and not spec.param(name).per_face
        }
        for name, expr in apply.args:  # a value the run cannot compute stops it here
            if not isinstance(expr, ir.Const):
                self.value(expr, env, site, f"{apply.operator}'s parameter '{name}'")
        recipe = spec.recipe_for(constants)
        out.vertices += recipe.new_vertices(n)
        outputs = dict(apply.outputs)
        ring = ring_order(recipe) if RING in outputs else None
        drawn: dict[str, list[tuple[int, int]]] = defaultdict(list)  # random starts, per role
        for k, template in enumerate(recipe.faces):
            degree = len(template.corners) if template.per_corner else n
            indices: range | tuple[int, ...] = range(n) if template.per_corner else (0,)
            self.spend(len(indices))
            role, output = template.role, outputs.get(template.role)
            if output is None and ring is not None and ring.slot[k] >= 0:
                # One of the faces around the cap: i is its place there (labelling.role_faces)
                m, slot = ring.per_corner, int(ring.slot[k])
                role, output = RING, outputs[RING]
                indices = tuple(i * m + slot for i in indices)
            role_site = dataclasses.replace(site, text=f"{site.text}, role '{role}'", faces=count)
            if bound and _random_start(output):
                # The start is drawn per parent face, one for all faces of the role: the
                # most faces any start gives a group bounds every draw.
                drawn[role] += [(degree, i) for i in indices]
                continue
            for i in indices:
                # A role face's own degree; i and n: its place on the parent, and the parent's.
                role_env = {**env, "i": float(i), "n": float(n), "degree": float(degree)}
                for group, share in self.labels_of(
                    output, parent, degree, i, role_env, site=role_site
                ):
                    if isinstance(group, ir.Apply):
                        child = (label, args, degree)
                        nested = dataclasses.replace(role_site, faces=count * share)
                        inner = self.made(group, child, count * share, role_env, bound, nested)
                        for made_group, number in inner.groups.items():
                            out.groups[made_group] += share * number
                        out.vertices += share * inner.vertices
                    else:
                        out.groups[group] += share
        for role, places in drawn.items():
            role_site = dataclasses.replace(site, text=f"{site.text}, role '{role}'", faces=count)
            made = self.most_by_start(outputs[role], n, places, env, role_site)
            for group, number in made.items():
                out.groups[group] += number
        return out

    def most_by_start(
        self,
        output: ir.Modulus,
        n: int,
        places: list[tuple[int, int]],
        env: dict,
        site: _Site,
    ) -> dict[Group, float]:
        """Per group, the most role faces of one parent it gets over the modulus's starts;
        `places` are the role's faces (degree, i) on one parent, which share one start."""
        m = len(output.labels)
        most: dict[Group, float] = defaultdict(float)
        self.spend(m * len(places))
        for start in range(m):
            made: dict[Group, float] = defaultdict(float)
            for degree, i in places:
                role_env = {**env, "i": float(i), "n": float(n), "degree": float(degree)}
                choice = output.labels[(i + start) % m]
                made[self.label_group(choice, degree, role_env, site)] += 1.0
            for group, number in made.items():
                most[group] = max(most[group], number)
        return most

    def labels_of(
        self,
        output,
        parent: Group,
        degree: int,
        i: int,
        env: dict,
        bound: bool = False,
        site: _Site | None = None,
    ):
        """[(group or nested Apply, share)] for one role face (for a bound, each label of a
        random-start modulus in full)."""
        label, args, _ = parent
        site = site or _Site("a role", None, 0.0)
        if output is None:
            return [((label, args, degree), 1.0)]
        if isinstance(output, ir.Apply):
            return [(output, 1.0)]
        if isinstance(output, ir.LabelOut):
            return [(self.label_group(output, degree, env, site), 1.0)]
        m = len(output.labels)
        if output.start is not None:
            choice = output.labels[(i + output.start) % m]
            return [(self.label_group(choice, degree, env, site), 1.0)]
        if _random_start(output):
            self.note(
                "a modulus with a random start: its per-label counts are expected values, "
                "and max faces takes the most any start gives"
            )
        share = 1.0 if bound else 1.0 / m
        return [(self.label_group(choice, degree, env, site), share) for choice in output.labels]

    def label_group(self, out: ir.LabelOut, degree: int, env: dict, site: _Site) -> Group:
        values = []
        name = self.program.labels[out.label].name
        for k, e in enumerate(out.args):
            v = self.value(
                e,
                env,
                site,
                f"argument {k + 1} of label {name}",
                unknown="a label argument reads geometry; its value is taken as 0",
            )
            values.append(0.0 if v is None else v)
        values += [0.0] * (self.arity - len(values))
        return (out.label, tuple(values), degree)


def _mean_valence(corners: float, vertices: float) -> dict[int, float]:
    """Valences k and k + 1 with the right mean (corners / vertices) and number."""
    mean = corners / vertices if vertices else 0.0
    low = math.floor(mean)
    high = (mean - low) * vertices
    return {low: vertices - high, low + 1: high}


def _reads_parent(output) -> set[str]:
    """What a scheme role's output reads of the face it is made beside: "label" (it keeps
    the parent's label, or reads its label arguments) and "n" (the parent's degree)."""
    if output is None:
        return {"label"}
    reads: set[str] = set()
    labels = output.labels if isinstance(output, ir.Modulus) else (output,)
    stack = [e for lab in labels for e in lab.args]
    while stack:
        e = stack.pop()
        if isinstance(e, ir.LabelArg):
            reads.add("label")
        elif isinstance(e, ir.Query) and e.name == "n":
            reads.add("n")
        stack += ir.children(e)
    return reads


@lru_cache(maxsize=512)
def _recipe_valences(operator: str, constants: tuple, n: int) -> tuple[int | None, tuple[int, ...]]:
    """(edges each corner of an n-gon gains, valences of the vertices the operator makes on
    it), read off one application to an n-gon prism's cap; gain None if corners differ."""
    if n < 3:
        return None, ()
    cap = prism(n)
    try:
        out = apply_operator(cap, operator, [1], **dict(constants)).mesh
    except (FacelsysError, ValueError):
        return None, ()
    before, after = cap.topology.vertex_valence, out.topology.vertex_valence
    corners = cap.corner_vertex[cap.face_offsets[1] : cap.face_offsets[2]]
    gains = set((after[corners] - before[corners]).tolist())
    made = tuple(sorted(after[cap.n_vertices :].tolist()))
    return (gains.pop() if len(gains) == 1 else None), made


def _patch_valences(alternatives, n: int) -> tuple[int | None, tuple[int, ...]]:
    """Corner gain and new-vertex valences of a rule on an n-gon; gain None when they are
    not the same for every face it rewrites (alternatives that differ, nested operators)."""
    results = set()
    for alternative in alternatives:
        apply = alternative.apply
        if any(isinstance(out, ir.Apply) for _, out in apply.outputs):
            return None, ()
        spec = get_operator(apply.operator)
        constants = tuple(
            (name, e.value)
            for name, e in apply.args
            if isinstance(e, ir.Const) and not spec.param(name).per_face
        )
        results.add(_recipe_valences(apply.operator, constants, n))
    return results.pop() if len(results) == 1 else (None, ())


def _random_start(output: object) -> bool:
    """A modulus whose start is drawn per parent face, over labels that differ."""
    return isinstance(output, ir.Modulus) and output.start is None and len(set(output.labels)) > 1


def deterministic(program: ir.Program) -> bool:
    """No stochastic alternatives, random guards or random-start moduli: one run stands for
    every run."""

    def drawn(output: object) -> bool:
        if isinstance(output, ir.Apply):
            return any(drawn(o) for _, o in output.outputs)
        return _random_start(output)

    def random(e) -> bool:
        return isinstance(e, ir.Rand) or any(random(c) for c in ir.children(e))

    steps = [*program.each, *(s for _, items in program.at for s in items), *program.final]
    return all(
        len(rule.alternatives) == 1
        and (rule.guard is None or not random(rule.guard))
        and not any(drawn(a.apply) for a in rule.alternatives)
        for rule in program.rules
    ) and not any(drawn(o) for s in steps if isinstance(s, ir.Scheme) for _, o in s.outputs)
