"""Where the benchmarks find the public maps and instances (``../shared`` by default)."""

from __future__ import annotations

import os
from pathlib import Path

SHARED_ENV = "AGVTWIN_SHARED"


def shared_dir() -> Path:
    """The folder with the shared maps and benchmarks.

    ``$AGVTWIN_SHARED`` when set; else ``../shared`` from the current folder; else the ``shared``
    folder beside a source checkout of agvtwin (so the benchmarks work from any folder there).
    """
    if os.environ.get(SHARED_ENV):
        return Path(os.environ[SHARED_ENV])
    here = Path("../shared")
    if here.is_dir():
        return here
    checkout = Path(__file__).resolve().parents[3]  # src/agvtwin/bench/data.py -> checkout
    return checkout.parent / "shared"
