"""Typed construction of frozen parameter dataclasses from user mappings.

Every component with parameters (a tracker, a speed controller, a course builder,
:class:`~pathbench.model.vehicle.params.VehicleParams`) declares them as a frozen
dataclass with type hints. :func:`build` turns a mapping from YAML or the CLI into
such a dataclass: unknown keys are refused with a did-you-mean, values are checked
against the field's type (``bool`` is not a number, ``"fast"`` is not a float),
and ``ValueError`` raised by the dataclass's own ``__post_init__`` validation is
turned into a :class:`ConfigError` naming the key.

A field's documentation lives in its metadata: ``doc`` (the meaning, without a unit) and
``unit`` (``"m"``, ``"1/s"``; ``"-"`` for a dimensionless number, ``""`` for a field that is
not a quantity), read by :func:`describe` and :func:`field_unit` for ``pathbench list``,
``validate``, the campaign reference and the units of ``metrics.parquet``. Field names
carry no unit (but for historical YAML keys such as ``max_time_s``, kept because they are
part of job ids).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.yamlio import where

P = TypeVar("P")


class ParamError(ValueError):
    """Raised by a ``__post_init__`` to reject one field: ``ParamError("k", "must be > 0")``."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def whole_steps(field: str, hz: float, dt: float) -> int:
    """Steps of ``dt`` [s] in one period of a rate ``hz`` [Hz] that must be a whole number
    of them (the control rate, each sensor's rate).

    Raises
    ------
    ParamError
        ``field``: the period is shorter than ``dt`` or not a whole multiple of it.
    """
    ratio = 1.0 / (hz * dt)
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise ParamError(field, f"the period 1/{hz:g} s must be a whole multiple of dt = {dt:g} s")
    return int(round(ratio))


def radians_from_degrees(values: Mapping[str, Any], deg_keys: Mapping[str, str]) -> dict[str, Any]:
    """``values`` with each degree-valued key of ``deg_keys`` (``bank_deg``) replaced by its
    radian field (``bank``): how campaigns and the command line take angles at the edge.

    Raises
    ------
    ParamError
        The degree key whose value is not a number.
    """
    out = dict(values)
    for deg_key, rad_key in deg_keys.items():
        if deg_key in out:
            v = out.pop(deg_key)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ParamError(deg_key, f"expected a number, got {v!r}")
            out[rad_key] = math.radians(v)
    return out


def require(
    obj: Any, *, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()
) -> None:
    """Range checks for a ``__post_init__``: raise :class:`ParamError` on the first failure."""
    for name in positive:
        if not getattr(obj, name) > 0:
            raise ParamError(name, f"must be > 0, got {getattr(obj, name)}")
    for name in non_negative:
        if not getattr(obj, name) >= 0:
            raise ParamError(name, f"must be >= 0, got {getattr(obj, name)}")


def _type_name(tp: Any) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, str(tp)
    )


def coerce(value: Any, tp: Any, key: str) -> Any:
    """Check ``value`` against the annotation ``tp`` and convert it (int → float).

    Raises
    ------
    ConfigError
        With ``key`` set, if the value has the wrong type.
    """
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return coerce(value, arg, key)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0]
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        if value in allowed:
            return value
        raise ConfigError(
            f"expected one of {', '.join(map(str, allowed))}, got {value!r}",
            key=key,
            hint=suggest(str(value), [str(a) for a in allowed]),
        )
    if origin in (tuple, list):
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise ConfigError(f"expected a list, got {value!r}", key=key)
        inner = args[0] if args else Any
        return tuple(coerce(v, inner, f"{key}[{i}]") for i, v in enumerate(value))
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"expected a number, got {value!r}", key=key)
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"expected a finite number, got {value!r}", key=key)
        return value
    if tp is int:
        if isinstance(value, bool):
            raise ConfigError(f"expected an integer, got {value!r}", key=key)
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not isinstance(value, int):
            raise ConfigError(f"expected an integer, got {value!r}", key=key)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, got {value!r}", key=key)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"expected a string, got {value!r}", key=key)
        return value
    if isinstance(tp, type) and not isinstance(value, tp):
        raise ConfigError(f"expected {_type_name(tp)}, got {value!r}", key=key)
    return value


def field_names(cls: type) -> list[str]:
    """Names of the init fields of dataclass ``cls``."""
    return [f.name for f in dataclasses.fields(cls) if f.init]


@functools.lru_cache(maxsize=256)
def _fields(cls: type) -> tuple[dict[str, Any], list[str]]:
    """The type hints and init field names of a dataclass (resolving string annotations
    costs ~60 µs a class: a campaign builds one per job)."""
    return typing.get_type_hints(cls), field_names(cls)


def build(
    cls: type[P],
    values: Mapping[str, Any] | None,
    *,
    prefix: str = "",
    base: P | None = None,
) -> P:
    """Construct dataclass ``cls`` from ``values``, checking every key and type.

    Parameters
    ----------
    cls
        A (frozen) dataclass type with type-hinted fields.
    values
        User mapping (a :class:`~pathbench.core.yamlio.LocatedDict` keeps file and line).
    prefix
        Dotted key path of the mapping, used in error messages.
    base
        An instance whose values serve as defaults (e.g. a vehicle preset).

    Raises
    ------
    ConfigError
        Unknown key (with did-you-mean), wrong type or a value the dataclass refuses.
    """
    values = {} if values is None else values
    if not isinstance(values, Mapping):
        file, line = where(values)
        raise ConfigError(f"expected a mapping, got {values!r}", file=file, line=line, key=prefix)
    hints, names = _fields(cls)
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        file, line = where(values, key)
        if key not in names:
            raise ConfigError(
                "unknown parameter", file=file, line=line, key=dotted, hint=suggest(str(key), names)
            )
        try:
            kwargs[key] = coerce(value, hints[key], dotted)
        except ConfigError as exc:
            raise exc.located(file=file, line=line) from None
    try:
        if base is not None:
            return dataclasses.replace(base, **kwargs)  # type: ignore[type-var]
        return cls(**kwargs)
    except ParamError as exc:
        file, line = where(values, exc.field)
        dotted = f"{prefix}.{exc.field}" if prefix else exc.field
        raise ConfigError(exc.message, file=file, line=line, key=dotted) from None
    except TypeError as exc:  # a missing required field
        file, line = where(values)
        raise ConfigError(str(exc), file=file, line=line, key=prefix or None) from None


def field_unit(cls: type, name: str) -> str:
    """The unit of the field ``name`` of the dataclass ``cls``: its metadata ``unit``, the one
    place a unit is written (``"-"`` for a dimensionless number, ``""`` for a field that is
    not a quantity: a name, a choice, a flag); empty if it has none or no such field."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return str(f.metadata.get("unit", ""))
    return ""


def describe(cls: type) -> list[tuple[str, str, Any, str]]:
    """(name, type, default, doc) of each field, for ``pathbench list``.

    The doc is read from ``metadata={"doc": ...}`` on the field if present.
    """
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = "(required)"
        tp = hints[f.name]
        tname = tp.__name__ if isinstance(tp, type) else str(tp).replace("typing.", "")
        out.append((f.name, tname, default, f.metadata.get("doc", "")))
    return out


@dataclasses.dataclass(frozen=True)
class Bound:
    """A tunable parameter's search range, declared once in its ``Params`` field metadata::

        k: float = field(
            default=2.5, metadata={"doc": "gain", "unit": "1/s", "tune": (0.1, 20, "log")}
        )

    ``scale`` is ``log`` (searched uniformly in log10, for positive scale factors) or
    ``linear``."""

    name: str
    low: float
    high: float
    scale: str = "linear"

    def __post_init__(self) -> None:
        if self.scale not in ("log", "linear"):
            raise ValueError(f"{self.name}: tune scale must be log or linear, got {self.scale!r}")
        if not self.low < self.high:
            raise ValueError(f"{self.name}: tune bounds need low < high, got {self.low, self.high}")
        if self.scale == "log" and not self.low > 0:
            raise ValueError(f"{self.name}: a log-scale bound needs low > 0, got {self.low}")

    def to_unit(self, x: float) -> float:
        """The search coordinate of value ``x`` (log10 of it on a log scale)."""
        return math.log10(x) if self.scale == "log" else float(x)

    def from_unit(self, u: float) -> float:
        """The value at search coordinate ``u``, rounded to 4 significant digits (so a
        tuned gain reads back exactly from YAML and its job id is stable)."""
        x = 10.0**u if self.scale == "log" else float(u)
        x = min(max(x, self.low), self.high)
        return float(f"{x:.4g}")

    @property
    def unit_bounds(self) -> tuple[float, float]:
        return self.to_unit(self.low), self.to_unit(self.high)

    def at_bound(self, x: float, tol: float = 0.02) -> str | None:
        """``low``/``high`` if ``x`` lies within ``tol`` of the search range's width of that
        end (a tuned gain there may be held back by the bound), else None."""
        lo, hi = self.unit_bounds
        u = self.to_unit(x)
        if u <= lo + tol * (hi - lo):
            return "low"
        if u >= hi - tol * (hi - lo):
            return "high"
        return None


def tunable(cls: type) -> list[Bound]:
    """The tunable fields of dataclass ``cls`` (those whose metadata has ``tune``)."""
    out = []
    for f in dataclasses.fields(cls):
        spec = f.metadata.get("tune")
        if spec is None:
            continue
        lo, hi, *scale = spec
        out.append(Bound(f.name, float(lo), float(hi), scale[0] if scale else "linear"))
    return out
