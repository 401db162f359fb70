"""Where the benchmarks find the public maps and instances (``../shared`` by default)."""

from __future__ import annotations

import os
from pathlib import Path

from agvtwin.errors import ParameterError

SHARED_ENV = "AGVTWIN_SHARED"


def shared_places() -> list[Path]:
    """Where the shared folder is looked for, in order: ``$AGVTWIN_SHARED`` alone when set;
    else ``shared`` and ``../shared`` from the current folder, and the ``shared`` folder beside
    a source checkout of agvtwin (not beside an installed package: that is site-packages)."""
    if os.environ.get(SHARED_ENV):
        return [Path(os.environ[SHARED_ENV])]
    places = [Path("shared"), Path("../shared")]
    checkout = Path(__file__).resolve().parents[3]  # src/agvtwin/bench/data.py -> checkout
    if (checkout / "pyproject.toml").is_file():
        places.append(checkout.parent / "shared")
    return places


def shared_dir() -> Path:
    """The folder with the shared maps and benchmarks: the first of :func:`shared_places`
    that exists.

    Raises:
        ParameterError: when none does, saying where it looked.
    """
    places = shared_places()
    for place in places:
        if place.is_dir():
            return place
    looked = ", ".join(str(p.resolve()) for p in places)
    raise ParameterError(
        f"the shared maps and benchmarks are not found (looked in {looked}); set "
        f"${SHARED_ENV} to the folder that holds them"
    )
