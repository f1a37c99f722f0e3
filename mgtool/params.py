"""Typed, validated parameter sets.

A model declares its parameters as :class:`Parameter` specifications (name,
SI unit, allowed range, default, description).  A :class:`ParameterSet` is an
immutable mapping of values validated against those specifications once, at
the boundary (construction, ``replace``, TOML loading, the CLI's ``--set``).
Inside the library every number is SI.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Iterable, Iterator, Mapping

from .errors import ParameterError


@dataclass(frozen=True)
class Parameter:
    """Specification of one model parameter.

    Parameters
    ----------
    name : str
        Identifier used in scripts, TOML files and ``--set NAME=VALUE``.
    unit : str
        SI unit, e.g. ``"kg m^2"``; ``"1"`` for dimensionless.
    default : float
        Default value (SI).
    lower, upper : float
        Allowed range.  ``lower_open``/``upper_open`` make an end exclusive.
    description : str
        One line for docs and ``--help``.
    integer : bool
        Value must be a whole number (tooth numbers, phase counts).
    """

    name: str
    unit: str
    default: float
    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    upper_open: bool = False
    description: str = ""
    integer: bool = False

    def range_text(self) -> str:
        lo = "(" if self.lower_open or self.lower == -math.inf else "["
        hi = ")" if self.upper_open or self.upper == math.inf else "]"
        return f"{lo}{self.lower:g}, {self.upper:g}{hi} {self.unit}"

    def check(self, value: object) -> float:
        """Return ``value`` as float or raise :class:`ParameterError`."""
        if isinstance(value, bool):  # TOML true/false would pass float()
            raise ParameterError(
                f"parameter {self.name!r}: value {value!r} is a boolean, not a number; "
                f"allowed range {self.range_text()}")
        try:
            v = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ParameterError(
                f"parameter {self.name!r}: value {value!r} is not a number; "
                f"allowed range {self.range_text()}") from None
        bad = (not math.isfinite(v)
               or v < self.lower or v > self.upper
               or (self.lower_open and v == self.lower)
               or (self.upper_open and v == self.upper))
        if bad:
            raise ParameterError(
                f"parameter {self.name!r} = {v:g} {self.unit} is outside the "
                f"allowed range {self.range_text()}")
        if self.integer and v != round(v):
            raise ParameterError(
                f"parameter {self.name!r} = {v:g} must be a whole number "
                f"(range {self.range_text()})")
        return v


class ParameterSet(Mapping[str, float]):
    """Immutable, validated mapping ``name -> value`` (SI units).

    Examples
    --------
    >>> from models.paper_4dof import build
    >>> p = build().default_params().replace(J_l=3e-4)
    >>> p["J_l"]
    0.0003
    """

    __slots__ = ("_specs", "_values")

    def __init__(self, specs: Iterable[Parameter], values: Mapping[str, object] | None = None):
        specs = tuple(specs)
        by_name = {s.name: s for s in specs}
        values = dict(values or {})
        unknown = sorted(set(values) - set(by_name))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(unknown)}; known parameters: "
                f"{', '.join(by_name)}")
        checked = {}
        for s in specs:
            checked[s.name] = s.check(values.get(s.name, s.default))
        object.__setattr__(self, "_specs", MappingProxyType(by_name))
        object.__setattr__(self, "_values", MappingProxyType(checked))

    def __setattr__(self, name, value):  # frozen
        raise AttributeError("ParameterSet is immutable; use .replace(...)")

    def __getitem__(self, key: str) -> float:
        try:
            return self._values[key]
        except KeyError:
            raise ParameterError(
                f"unknown parameter {key!r}; known parameters: {', '.join(self._values)}") from None

    def __contains__(self, key: object) -> bool:
        return key in self._values

    def get(self, key: str, default=None):
        return self._values.get(key, default)

    def __getattr__(self, key: str) -> float:
        if key.startswith("_"):
            raise AttributeError(key)
        return self[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v:g}" for k, v in self._values.items())
        return f"ParameterSet({inner})"

    def __eq__(self, other):
        return isinstance(other, ParameterSet) and dict(self._values) == dict(other._values)

    def __hash__(self):
        return hash(tuple(self._values.items()))

    @property
    def specs(self) -> Mapping[str, Parameter]:
        return self._specs

    def unit(self, name: str) -> str:
        self[name]  # raises a clear error for an unknown name
        return self._specs[name].unit

    def replace(self, **changes: object) -> "ParameterSet":
        """A new set with ``changes`` applied (validated)."""
        vals = dict(self._values)
        vals.update(changes)
        return ParameterSet(self._specs.values(), vals)

    def vector(self) -> list[float]:
        """Values in declaration order (the CasADi parameter vector ``p``)."""
        return list(self._values.values())

    # ----------------------------------------------------------------- TOML
    def to_toml(self) -> str:
        """TOML text: one ``name = value  # unit, description`` line each."""
        lines = ["# mgtool parameter set; SI units", "[params]"]
        for name, v in self._values.items():
            s = self._specs[name]
            lines.append(f"{name} = {v!r}  # [{s.unit}] {s.description}")
        return "\n".join(lines) + "\n"

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_toml())

    def load(self, path: str | Path) -> "ParameterSet":
        """This set updated from a TOML file (table ``[params]`` or top level)."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ParameterError(f"parameter file {path} does not exist") from None
        except tomllib.TOMLDecodeError as e:
            raise ParameterError(f"parameter file {path} is not valid TOML: {e}") from e
        table = data.get("params", data)
        if not isinstance(table, dict):
            raise ParameterError(f"parameter file {path}: [params] must be a table")
        return self.replace(**table)


def parse_assignments(items: Iterable[str]) -> dict[str, float]:
    """Parse ``NAME=VALUE`` strings (the CLI's ``--set``)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ParameterError(f"--set expects NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(
                f"--set {item!r}: value {value!r} of parameter {name.strip()!r} is not a number") from None
    return out
