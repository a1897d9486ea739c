"""Exceptions of the synthesis package (all are ``ValueError`` subclasses)."""

from __future__ import annotations


class SynthesisError(ValueError):
    """Base class of user-facing synthesis errors (bad system, bad weights, bad options)."""


class InfeasibleError(SynthesisError):
    """The design problem has no solution; the message says which check found it and what to relax."""


class SolverError(SynthesisError):
    """The numerical solver failed; carries the solver's status and what to try.

    Attributes
    ----------
    status : the solver's status string (e.g. Clarabel's ``"InsufficientProgress"``).
    """

    def __init__(self, message: str, *, status: str | None = None) -> None:
        self.status = status
        super().__init__(message if status is None else f"{message} (solver status: {status})")
