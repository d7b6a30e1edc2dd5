"""Back-end options: each back-end declares its own in one typed class (docs/architecture.md).

A back-end's options class is a frozen dataclass deriving from :class:`BackendOptions` whose
fields are made with :func:`option` (default, bounds, help). That one declaration is the source
of the core's validation, of the API's ``options`` schema (and so the SDK's, checked by a test),
of the CLI's flags and of the options table in docs/planning.md.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, Self

from .errors import FieldError

Kind = Literal["float", "int", "bool", "choice"]


@dataclass(frozen=True)
class OptionSpec:
    """One option as the surfaces see it: name, kind, default, bounds or choices, help."""

    name: str
    kind: Kind
    default: Any
    help: str
    ge: float | None = None
    le: float | None = None
    choices: tuple[str, ...] = ()
    nullable: bool = False  # None is a value (meaning "the back-end's own rule")

    def check(self, value: Any) -> None:
        """Raise :class:`FieldError` on ``options.<name>`` unless ``value`` is valid."""
        loc = ("options", self.name)
        if value is None:
            if not self.nullable:
                raise FieldError(loc, "must be given (null is not allowed)")
            return
        if self.kind == "choice":
            if value not in self.choices:
                raise FieldError(loc, f"must be one of {', '.join(self.choices)}, got {value!r}")
            return
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise FieldError(loc, f"must be true or false, got {value!r}")
            return
        number = (int,) if self.kind == "int" else (int, float)
        if isinstance(value, bool) or not isinstance(value, number):
            raise FieldError(
                loc, f"must be a{'n integer' if self.kind == 'int' else ' number'}, got {value!r}"
            )
        if not math.isfinite(value):
            raise FieldError(loc, f"must be finite, got {value!r}")
        if self.ge is not None and value < self.ge:
            raise FieldError(loc, f"must be >= {self.ge:g}, got {value!r}")
        if self.le is not None and value > self.le:
            raise FieldError(loc, f"must be <= {self.le:g}, got {value!r}")


def option(default: Any, *, help: str, ge: float | None = None, le: float | None = None) -> Any:
    """A field of a :class:`BackendOptions` class (bounds inclusive; choices come from a
    ``Literal`` annotation)."""
    return field(default=default, metadata={"help": help, "ge": ge, "le": le})


@dataclass(frozen=True)
class BackendOptions:
    """Base of every back-end's options (a back-end without options uses it as is)."""

    __hexapose_options__: ClassVar[bool] = True

    def __post_init__(self) -> None:
        for spec in self.specs():
            spec.check(getattr(self, spec.name))

    @classmethod
    def specs(cls) -> tuple[OptionSpec, ...]:
        return _specs(cls)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Self:
        """The options of this class among ``values`` (other back-ends' keys are ignored)."""
        own = {s.name for s in cls.specs()}
        return cls(**{k: v for k, v in values.items() if k in own})


_SPECS: dict[type, tuple[OptionSpec, ...]] = {}


def _specs(cls: type[BackendOptions]) -> tuple[OptionSpec, ...]:
    if cls not in _SPECS:
        _SPECS[cls] = _read_specs(cls)
    return _SPECS[cls]


def _read_specs(cls: type[BackendOptions]) -> tuple[OptionSpec, ...]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        tp, nullable = hints[f.name], False
        args = typing.get_args(tp)
        if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
            rest = [a for a in args if a is not type(None)]
            nullable, tp = len(rest) < len(args), rest[0]
            args = typing.get_args(tp)
        if typing.get_origin(tp) is Literal:
            kind: Kind = "choice"
        else:
            kind = {float: "float", int: "int", bool: "bool"}[tp]  # type: ignore[assignment]
        out.append(
            OptionSpec(
                name=f.name,
                kind=kind,
                default=f.default,
                help=f.metadata["help"],
                ge=f.metadata["ge"],
                le=f.metadata["le"],
                choices=tuple(args) if kind == "choice" else (),
                nullable=nullable,
            )
        )
    return tuple(out)
