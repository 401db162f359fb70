"""One entry point that reads any floor map agvtwin knows, chosen by the file's suffix."""

from __future__ import annotations

import math
from pathlib import Path

from agvtwin.errors import MapError
from agvtwin.floor.domain import Pose
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.movingai import read_movingai_map
from agvtwin.floor.rosmap import read_image_map, read_ros_map


def read_map(
    path: Path, resolution: float | None = None, origin: Pose | None = None
) -> OccupancyGrid:
    """Read a floor map.

    Args:
        path: a ROS map_server YAML (``.yaml``/``.yml``), a MovingAI ``.map``, or a plain image
            (PGM, PNG, ...), which then needs ``resolution``.
        resolution: metres per pixel of a plain image, or metres per cell of a MovingAI map
            (default 1.0). Refused for a YAML map, which names its own.
        origin: world pose of the lower-left corner, for a plain image or a MovingAI map.

    Raises:
        MapError: if the file is missing, unreadable, or a plain image has no resolution.
    """
    path = Path(path)
    if not path.exists():
        raise MapError(f"{path}: no such file")
    if path.is_dir():
        raise MapError(f"{path}: is a directory; give a map file (.yaml, .map, .pgm or .png)")
    if resolution is not None and not (math.isfinite(resolution) and resolution > 0):
        raise MapError(f"{path}: --resolution must be a number > 0 (metres), got {resolution}")
    if origin is not None and not all(map(math.isfinite, (origin.x, origin.y, origin.yaw))):
        raise MapError(f"{path}: --origin must be finite numbers, got {origin}")
    try:
        return _read(path, resolution, origin)
    except OSError as exc:  # unreadable: permissions, I/O errors, a file that vanished
        name = exc.filename or path
        raise MapError(f"{name}: cannot read ({exc.strerror or exc})") from None


def _read(path: Path, resolution: float | None, origin: Pose | None) -> OccupancyGrid:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        if resolution is not None or origin is not None:
            raise MapError(
                f"{path}: a ROS map YAML names its own resolution and origin; --resolution and "
                "--origin are for plain images and MovingAI maps (edit the YAML to change them)"
            )
        return read_ros_map(path)
    if suffix == ".map":
        return read_movingai_map(path, cell_size=resolution or 1.0, origin=origin or Pose())
    if resolution is None:
        raise MapError(
            f"{path}: a plain image needs --resolution (metres per pixel), or give the ROS map "
            "YAML that names it"
        )
    return read_image_map(path, resolution=resolution, origin=origin or Pose())
