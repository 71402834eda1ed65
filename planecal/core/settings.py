"""Declarative bounds on configuration fields, checked the same way for every scenario table.

A config dataclass declares each field's valid range in its metadata
(``field(default=..., metadata=within(lo, hi))``) and its string choices as a ``typing.Literal``
type (defined once, where the choice is interpreted); `check_value` enforces them with one-line
messages naming where the value came from and what would be valid.
"""

from __future__ import annotations

import math
import typing
from dataclasses import MISSING, fields, is_dataclass

from planecal.core.errors import PlanecalError, ScenarioError


def within(lo: float, hi: float) -> dict:
    """Field metadata: a number (or each number of a pair) in [lo, hi]."""
    return {"range": (lo, hi)}


def subset_of(valid: tuple[str, ...]) -> dict:
    """Field metadata: a non-empty list of distinct names among ``valid``, kept in its order."""
    return {"choices": tuple(valid)}


def table_fields(cls) -> dict:
    """{name: (type hint, metadata)} of a config dataclass."""
    hints = typing.get_type_hints(cls)
    return {f.name: (hints[f.name], f.metadata) for f in fields(cls)}


def check_value(where: str, value, hint, meta):
    """The value converted to the field's type, or a ScenarioError saying what is valid."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} must be true or false; got {value!r}")
        return value
    if origin is typing.Literal or hint is str:
        if not isinstance(value, str) or (args and value not in args):
            valid = f"one of {', '.join(args)}" if args else "a string"
            raise ScenarioError(f"{where} must be {valid}; got {value!r}")
        return value
    if hint in (int, float):
        return _number(where, value, hint, meta.get("range"))
    if origin is tuple and args == (str, ...):  # names among meta["choices"] (subset_of)
        valid = meta["choices"]
        if (
            not isinstance(value, list)
            or not value
            or len(set(value)) != len(value)
            or any(v not in valid for v in value)
        ):
            raise ScenarioError(
                f"{where} must be a non-empty list of distinct chains from "
                f"{list(valid)}; got {value!r}"
            )
        return tuple(v for v in valid if v in value)
    if origin is tuple and len(args) in (2, 3) and len(set(args)) == 1 and args[0] in (int, float):
        lo_hi = meta.get("range")
        count = ("two", "three")[len(args) - 2]
        try:
            if not isinstance(value, list) or len(value) != len(args):
                raise ScenarioError(f"not {count} values")
            pair = tuple(_number(where, v, args[0], lo_hi) for v in value)
        except PlanecalError:
            raise ScenarioError(
                f"{where} must be a list of {count} values, each "
                f"{_describe(args[0], lo_hi)}; got {value!r}"
            ) from None
        if meta.get("ordered") and not pair[0] < pair[1]:
            raise ScenarioError(f"{where} must be [low, high] with low < high; got {value!r}")
        return pair
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis and is_dataclass(args[0]):
        if not isinstance(value, list):
            raise ScenarioError(f"{where} must be a list of tables; got {value!r}")
        return tuple(check_table(f"{where}[{i}]", v, args[0]) for i, v in enumerate(value))
    raise TypeError(f"no scenario check for a field of type {hint!r} ({where})")


def check_table(where: str, value, cls):
    """One table of a list of tables (``[bench] planes``): its keys checked as a scenario
    table's, the ones without a default required, then ``cls(**values)``."""
    spec = table_fields(cls)
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} must be a table {{{', '.join(spec)}}}; got {value!r}")
    unknown = [k for k in value if k not in spec]
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r}; valid: {', '.join(spec)}")
    required = [
        f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING
    ]
    missing = [k for k in required if k not in value]
    if missing:
        raise ScenarioError(f"{where}: {missing[0]!r} is required; the keys: {', '.join(spec)}")
    values = {k: check_value(f"{where} {k}", v, *spec[k]) for k, v in value.items()}
    try:
        return cls(**values)
    except PlanecalError as e:
        raise ScenarioError(f"{where}: {e}") from None


def _number(where: str, value, kind, lo_hi):
    ok = (
        (isinstance(value, int) and not isinstance(value, bool))
        if kind is int
        else (
            isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        )
    )
    if ok and lo_hi is not None:
        ok = lo_hi[0] <= value <= lo_hi[1]
    if not ok:
        raise ScenarioError(f"{where} must be {_describe(kind, lo_hi)}; got {value!r}")
    return kind(value)


def _describe(kind, lo_hi) -> str:
    noun = "an integer" if kind is int else "a number"
    return f"{noun} in [{lo_hi[0]}, {lo_hi[1]}]" if lo_hi else noun
