"""Shared test fixtures."""

from __future__ import annotations

import os
import pathlib

import matplotlib

matplotlib.use("Agg")

REPO = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
AIRFRAMES = EXAMPLES / "airframes"
COMPLEIB = REPO / "data" / "compleib"

# keep compiled-code caches of the test run inside a per-run temporary folder unless set by the user
os.environ.setdefault("MHELI_CACHE", str(pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / "mheli-test-cache"))
