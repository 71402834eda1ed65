"""Exception base of planecal.

Every error planecal raises on bad input derives from `PlanecalError`, so a CLI can turn it into
one line and exit 2. Messages say what is wrong and what would be valid.
"""

from __future__ import annotations

import typing
from collections.abc import Iterable


class PlanecalError(ValueError):
    """Bad input or an impossible request; the message is one line for a human."""


class InvalidName(PlanecalError):
    """An unknown chain, joint, frame or parameter name."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        valid = list(valid)
        shown = ", ".join(valid[:12]) + (f", ... ({len(valid)} in all)" if len(valid) > 12 else "")
        super().__init__(f"unknown {kind} {name!r}; valid: {shown}")
        self.kind, self.name, self.valid = kind, name, valid


def check_choice(kind: str, value, choices) -> str:
    """``value`` if it is one of ``choices`` (a sequence of strings, or a ``typing.Literal`` of
    them), else a PlanecalError naming the valid ones. Every string choice is checked here."""
    valid = typing.get_args(choices) or tuple(choices)
    if not isinstance(value, str) or value not in valid:
        raise PlanecalError(f"unknown {kind} {value!r}; valid: {', '.join(valid)}")
    return value
