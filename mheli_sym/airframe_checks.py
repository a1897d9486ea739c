"""Validation helpers for airframe descriptions (no CasADi here).

Every check raises :class:`mheli_sym.errors.AirframeError` whose message names the file, the key
(``rotor_default.motor_gain``, ``contribution.E`` ...), the rotor (1-based index and name) where one is
concerned, what is wrong and what would be valid. The same helpers serve the TOML loader and the Python
API (:func:`mheli_sym.airframe.make_airframe`), so both give the same messages.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .errors import AirframeError

_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Where:
    """Location of a value for error messages: file, dotted key and rotor label."""

    file: str | None = None
    key: str | None = None
    rotor: str | None = None

    def at(self, key: str) -> Where:
        """The location of ``key`` inside this one (``contribution`` + ``E`` -> ``contribution.E``)."""
        return replace(self, key=key if not self.key else f"{self.key}.{key}")

    def for_rotor(self, index: int, count: int, name: str | None) -> Where:
        """The location of rotor ``index`` (0-based) of ``count``; messages count from 1."""
        label = f"rotor {index + 1} of {count}"
        if name:
            label += f" ('{name}')"
        return replace(self, rotor=label)

    def error(self, message: str) -> AirframeError:
        """An :class:`AirframeError` at this location (raise it)."""
        if self.rotor:
            message = f"{self.rotor}: {message}"
        err = AirframeError(message, file=self.file, key=self.key)
        err.rotor = self.rotor  # type: ignore[attr-defined]
        return err


def check_keys(
    table: Mapping[str, Any],
    allowed: Iterable[str],
    where: Where,
    *,
    what: str,
    required: Iterable[str] = (),
    hints: Mapping[str, str] | None = None,
) -> None:
    """Reject unknown keys (with a did-you-mean) and report missing required keys.

    Parameters
    ----------
    table : the mapping to check.
    allowed : the valid keys.
    where : location of ``table`` itself.
    what : how to call the table in messages ("the top level", "[rotor_default]" ...).
    required : keys that must be present.
    hints : extra advice for specific unknown keys (e.g. PX4's ``Ct``).
    """
    if not isinstance(table, Mapping):
        raise where.error(f"{what} must be a table of keys, got {type(table).__name__}")
    allowed = tuple(allowed)
    for key in table:
        if key in allowed:
            continue
        key_text = str(key)
        msg = f"unknown key '{key_text}' in {what}"
        close = difflib.get_close_matches(key_text, allowed, n=1, cutoff=0.6)
        if close:
            msg += f"; did you mean '{close[0]}'?"
        if hints and key_text in hints:
            msg += f" ({hints[key_text]})"
        msg += f" Valid keys: {', '.join(allowed)}"
        raise where.at(key_text).error(msg)
    for key in required:
        if key not in table:
            raise where.at(key).error(f"missing required key '{key}' in {what}")


def number(value: Any, where: Where, *, what: str = "a number") -> float:
    """A finite float; bools, strings and other types are errors."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise where.error(f"must be {what}, got {type(value).__name__} {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise where.error(f"must be finite, got {out}")
    return out


def positive(value: Any, where: Where, *, unit: str) -> float:
    """A finite float > 0 ``unit`` is printed in the message ("[kg]")."""
    out = number(value, where, what=f"a positive number {unit}")
    if out <= 0.0:
        raise where.error(f"must be > 0 {unit}, got {out:g}")
    return out


def nonnegative(value: Any, where: Where, *, unit: str) -> float:
    """A finite float >= 0."""
    out = number(value, where, what=f"a number >= 0 {unit}")
    if out < 0.0:
        raise where.error(f"must be >= 0 {unit}, got {out:g}")
    return out


def _is_sequence(value: Any) -> bool:
    return isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes))


def vector(value: Any, length: int | None, where: Where, *, what: str) -> np.ndarray:
    """A 1-D float array of ``length`` finite numbers (any length when None)."""
    if not _is_sequence(value):
        raise where.error(f"must be {what}, got {type(value).__name__} {value!r}")
    items = list(np.asarray(value, dtype=object).ravel()) if isinstance(value, np.ndarray) else list(value)
    if isinstance(value, np.ndarray) and value.ndim != 1:
        raise where.error(f"must be {what} (1-D), got an array of shape {value.shape}")
    if length is not None and len(items) != length:
        raise where.error(f"must be {what}, got {len(items)} value(s)")
    out = np.empty(len(items))
    for i, item in enumerate(items):
        if _is_sequence(item):
            raise where.error(f"must be {what}, but entry {i + 1} is a list")
        out[i] = number(item, where, what=f"{what} (entry {i + 1} is not a number)")
    return out


def matrix(value: Any, rows: int | None, cols: int | None, where: Where, *, what: str) -> np.ndarray:
    """A 2-D float array (list of rows) of the given shape; None leaves a dimension free."""
    if not _is_sequence(value) or len(value) == 0:
        raise where.error(f"must be {what} (a list of rows), got {value!r}")
    row_list = list(value)
    if rows is not None and len(row_list) != rows:
        raise where.error(f"must be {what}: expected {rows} rows, got {len(row_list)}")
    out_rows = []
    width = cols
    for i, row in enumerate(row_list):
        if not _is_sequence(row):
            raise where.error(f"must be {what}: row {i + 1} is not a list ({row!r})")
        if width is None:
            width = len(row)
        if len(row) != width:
            raise where.error(
                f"must be {what}: row {i + 1} has {len(row)} entries, expected {width}"
            )
        out_rows.append(vector(row, width, where, what=f"{what} (row {i + 1})"))
    return np.array(out_rows, dtype=float).reshape(len(out_rows), width or 0)


def identifier(value: Any, where: Where, *, what: str) -> str:
    """A C identifier (letters, digits, underscore; not starting with a digit)."""
    if not isinstance(value, str) or not _IDENTIFIER.match(value):
        raise where.error(
            f"{what} must be an identifier (letters, digits and '_', not starting with a digit; "
            f"it becomes the prefix of generated C code), got {value!r}"
        )
    return value


def label(value: Any, where: Where, *, what: str) -> str:
    """A non-empty string without leading/trailing blanks (rotor names)."""
    if not isinstance(value, str) or not value.strip() or value != value.strip():
        raise where.error(f"{what} must be a non-empty string without surrounding blanks, got {value!r}")
    return value


def inertia_matrix(value: Any, where: Where) -> np.ndarray:
    """Inertia (3, 3) [kg m^2] from 3 diagonal values or a 3x3 matrix: symmetric, positive definite,
    principal moments satisfying the triangle inequality (true of every rigid body)."""
    if _is_sequence(value) and len(value) == 3 and not any(_is_sequence(v) for v in value):
        diag = vector(value, 3, where, what="3 diagonal values [Ixx, Iyy, Izz] [kg m^2]")
        if np.any(diag <= 0):
            raise where.error(
                f"diagonal inertia must be > 0 [kg m^2] on every axis, got {diag.tolist()}"
            )
        inertia = np.diag(diag)
    else:
        inertia = matrix(
            value, 3, 3, where, what="3 diagonal values or a 3x3 matrix [kg m^2] (FRD, about the CoG)"
        )
    scale = float(np.max(np.abs(inertia)))
    asym = np.abs(inertia - inertia.T)
    if np.max(asym) > 1e-9 * max(scale, 1e-300):
        i, j = np.unravel_index(np.argmax(asym), asym.shape)
        raise where.error(
            f"inertia must be symmetric: I[{i + 1}][{j + 1}] = {inertia[i, j]:g} but "
            f"I[{j + 1}][{i + 1}] = {inertia[j, i]:g}"
        )
    inertia = 0.5 * (inertia + inertia.T)
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0:
        raise where.error(
            f"inertia must be positive definite, but its eigenvalues are {[float(f'{e:.6g}') for e in eig]}"
        )
    a, b, c = eig
    if a + b < c * (1.0 - 1e-9):
        raise where.error(
            f"principal moments {[float(f'{e:.6g}') for e in eig]} [kg m^2] violate the triangle "
            "inequality I1 + I2 >= I3 that every rigid body satisfies (check units and axes)"
        )
    return inertia
