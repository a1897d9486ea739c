"""``mheli model`` and ``mheli linearize`` (filled in by the universal-model work)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the model sub-commands."""
