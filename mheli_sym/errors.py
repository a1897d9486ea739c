"""Exceptions of mheli_sym.

Every error a user can cause derives from :class:`MheliError` (a ``ValueError``), so the command line
turns it into a one-line message and exit code 2 instead of a traceback.
"""

from __future__ import annotations


class MheliError(ValueError):
    """Base class of all user-facing errors of mheli_sym."""


class AirframeError(MheliError):
    """An airframe description is invalid.

    The message names the file, the key (and rotor) and what would be valid.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None) -> None:
        self.file = file
        self.key = key
        prefix = ""
        if file:
            prefix += f"{file}: "
        if key:
            prefix += f"key '{key}': "
        super().__init__(prefix + message)


class TrimError(MheliError):
    """A requested operating point cannot exist or the trim solver did not converge."""


class CodegenError(MheliError):
    """C code generation or compilation failed."""
