"""What the compiler knows of the operators, schemes and seeds a rule file may name: only what a
`Catalogue` it is given says. The default catalogue (`facelsys.catalogue.default_catalogue`)
reads the live registries, so an operator or scheme registered later is found too; a test or
a tool may give the compiler another.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from facelsys.lang.specs import ParamSpec, RoleSpec


class Signature(Protocol):
    """An operator or a scheme as a rule file uses it: named parameters and output roles."""

    @property
    def name(self) -> str: ...

    @property
    def params(self) -> tuple[ParamSpec, ...]: ...

    @property
    def roles(self) -> tuple[RoleSpec, ...]: ...


class SeedSignature(Protocol):
    """A seed shape: the names of its positional parameters."""

    @property
    def params(self) -> tuple[str, ...]: ...


class SeedFileError(Exception):
    """A seed mesh file that was read but is not a valid mesh: the message's first line says
    what is wrong, the lines after it the details."""


class SeedFiles(Protocol):
    """Seed mesh files: the file suffixes they may have (for hints), and their labels."""

    @property
    def formats(self) -> Collection[str]: ...

    def labels(self, path: Path) -> Mapping[str, int]:
        """Faces per label of the mesh file at `path`: `OSError` when it cannot be read,
        `SeedFileError` when it is not a valid mesh."""
        ...


@dataclass(frozen=True)
class Catalogue:
    """Everything a rule file may name besides its own labels and params.

    `operators` rewrite a rule's faces, and a role's output may be another operator (nested);
    `schemes` rewrite every face in a global step, and their roles take labels only.
    `check_seed(name, args)` says what is wrong with a seed's arguments, or None;
    `seed_files` reads a `seed mesh` file's labels.
    """

    operators: Mapping[str, Signature]
    schemes: Mapping[str, Signature]
    seeds: Mapping[str, SeedSignature]
    check_seed: Callable[[str, tuple[float, ...]], str | None]
    seed_files: SeedFiles
