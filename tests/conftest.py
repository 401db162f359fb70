"""Shared fixtures: small maps with known answers, and the real maps in ../shared."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from agvtwin.floor.pnm import write_pgm

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
FREE, UNKNOWN, OCCUPIED = 254, 205, 0


@pytest.fixture(scope="session")
def shared() -> Path:
    """The shared folder beside the project; CI always has it."""
    assert (SHARED / "maps").is_dir(), f"{SHARED} is missing: the tests read real maps from it"
    return SHARED


def zones_image(layout: list[str], px: int = 10) -> NDArray[np.uint8]:
    """A map image drawn from a zone layout: '.' free, '#' occupied, '?' unknown, px pixels each."""
    lut = {".": FREE, "#": OCCUPIED, "?": UNKNOWN}
    cells = np.array([[lut[c] for c in row] for row in layout], dtype=np.uint8)
    return np.kron(cells, np.ones((px, px), dtype=np.uint8))


def write_ros_map(
    directory: Path, image: NDArray[np.uint8], resolution: float = 0.1, extra: str = ""
) -> Path:
    """Write image.pgm and map.yaml into a directory and return the YAML path."""
    write_pgm(directory / "image.pgm", image)
    yaml_path = directory / "map.yaml"
    yaml_path.write_text(
        f"image: image.pgm\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\n"
        f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    )
    return yaml_path


def strict_json(text: str) -> Any:
    """``text`` parsed as JSON is defined: a bare ``NaN``, ``Infinity`` or ``-Infinity`` (what
    Python's json writes for numbers that are not finite, and strict parsers refuse) fails."""

    def refuse(word: str) -> Any:
        raise AssertionError(f"{word} is not JSON: {text[:200]}")

    return json.loads(text, parse_constant=refuse)
