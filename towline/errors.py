"""Errors a user sees as one line, with no traceback."""

from __future__ import annotations


class TowlineError(Exception):
    """Base of errors reported to the user as a single line (the CLI prints str(e) and exits 2)."""


class InputError(TowlineError, ValueError):
    """Bad input: names the field, the value given, and what is allowed.

    >>> str(InputError("cable.diameter", -1.0, "a finite length > 0 (m)"))
    'cable.diameter = -1.0: expected a finite length > 0 (m)'
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: expected {allowed}")


class SolverError(TowlineError, RuntimeError):
    """A computation that could not go on (blow-up, no convergence), with the reason."""
