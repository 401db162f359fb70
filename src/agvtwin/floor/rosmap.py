"""ROS map_server maps: a YAML file naming an image, its resolution and its origin.

The meaning of a pixel follows map_server: the occupancy of a grey level v is
``p = (255 - v) / 255`` (``v / 255`` with ``negate: 1``); a pixel is occupied when
``p > occupied_thresh``, free when ``p < free_thresh`` and unknown otherwise. Colour images are
averaged over R, G and B. ``mode: scale`` also makes every pixel that is not fully opaque unknown,
and ``mode: raw`` reads v in 0..100 as the occupancy in percent (anything else unknown). Levels
strictly between the thresholds count as "not free" for zoning in every mode. In trinary mode,
alpha is averaged in with the colour channels, as map_server does.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, ValidationError, field_validator

from agvtwin.errors import MapError, describe_validation_error
from agvtwin.floor.domain import PixelState, Pose
from agvtwin.floor.grid import OccupancyGrid, canonical_levels
from agvtwin.floor.images import Raster, read_raster

MapMode = Literal["trinary", "scale", "raw"]
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196

log = logging.getLogger(__name__)


class RosMapMeta(BaseModel):
    """The fields of a map_server YAML file."""

    model_config = ConfigDict(extra="ignore")

    image: str
    resolution: FiniteFloat = Field(gt=0)
    origin: list[FiniteFloat] = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    negate: bool = False
    occupied_thresh: FiniteFloat = Field(default=DEFAULT_OCCUPIED_THRESH, ge=0, le=1)
    free_thresh: FiniteFloat = Field(default=DEFAULT_FREE_THRESH, ge=0, le=1)
    mode: MapMode = "trinary"

    @field_validator("origin")
    @classmethod
    def _two_or_three(cls, v: list[float]) -> list[float]:
        if len(v) not in (2, 3):
            raise ValueError("origin must be [x, y] or [x, y, yaw]")
        return v

    @field_validator("negate", mode="before")
    @classmethod
    def _zero_or_one(cls, v: object) -> object:
        if v not in (0, 1, True, False):
            raise ValueError("negate must be 0 or 1")
        return v


def read_ros_map(yaml_path: Path) -> OccupancyGrid:
    """Read a ROS map_server map (YAML plus PGM or PNG image).

    Raises:
        MapError: if the YAML or its image is missing, malformed or inconsistent.
    """
    yaml_path = Path(yaml_path)
    if not yaml_path.is_file():
        raise MapError(f"{yaml_path}: no such file")
    try:
        data = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise MapError(f"{yaml_path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise MapError(f"{yaml_path}: not a ROS map YAML (expected keys image, resolution, origin)")
    try:
        meta = RosMapMeta.model_validate(data)
    except ValidationError as exc:
        raise MapError(describe_validation_error(str(yaml_path), exc)) from None
    image_path = Path(meta.image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    beside = yaml_path.parent / Path(meta.image.replace("\\", "/")).name
    if not image_path.is_file() and beside.is_file():
        # a map copied off the robot that saved it names the image where it was there
        log.warning("%s: its image %r does not exist; using %s beside it", yaml_path,
                    meta.image, beside)  # fmt: skip
        image_path = beside
    if not image_path.is_file():
        raise MapError(f"{yaml_path}: its image {meta.image!r} does not exist ({image_path}), "
                       f"nor does {beside.name} beside the YAML")  # fmt: skip
    origin = Pose(*[float(v) for v in meta.origin])
    return raster_to_grid(
        read_raster(image_path),
        resolution=meta.resolution,
        origin=origin,
        negate=meta.negate,
        occupied_thresh=meta.occupied_thresh,
        free_thresh=meta.free_thresh,
        mode=meta.mode,
        source=str(yaml_path),
    )


def read_image_map(
    image_path: Path,
    resolution: float,
    origin: Pose = Pose(),
    negate: bool = False,
    occupied_thresh: float = DEFAULT_OCCUPIED_THRESH,
    free_thresh: float = DEFAULT_FREE_THRESH,
) -> OccupancyGrid:
    """Read a plain PGM or PNG map with map_server's default thresholds."""
    return raster_to_grid(
        read_raster(image_path),
        resolution=resolution,
        origin=origin,
        negate=negate,
        occupied_thresh=occupied_thresh,
        free_thresh=free_thresh,
        source=str(image_path),
    )


def _occupancy_states(
    occupancy: NDArray[np.float64], occupied_thresh: float, free_thresh: float
) -> NDArray[np.uint8]:
    """Pixel states for occupancy values, in map_server's order (occupied is tested first)."""
    states = np.full(occupancy.shape, PixelState.UNKNOWN, dtype=np.uint8)
    states[occupancy < free_thresh] = PixelState.FREE
    states[occupancy > occupied_thresh] = PixelState.OCCUPIED
    return states


def raster_to_grid(
    raster: Raster,
    resolution: float,
    origin: Pose = Pose(),
    negate: bool = False,
    occupied_thresh: float = DEFAULT_OCCUPIED_THRESH,
    free_thresh: float = DEFAULT_FREE_THRESH,
    mode: MapMode = "trinary",
    source: str = "<memory>",
) -> OccupancyGrid:
    """Turn image pixels into an occupancy grid with map_server's semantics."""
    if not resolution > 0:
        raise MapError(f"{source}: resolution must be > 0 metres per pixel, got {resolution}")
    if free_thresh > occupied_thresh:
        raise MapError(
            f"{source}: free_thresh ({free_thresh}) must not exceed occupied_thresh "
            f"({occupied_thresh})"
        )
    unknown = raster.alpha < 255 if (mode == "scale" and raster.alpha is not None) else None
    alpha_averaged = mode == "trinary" and raster.alpha is not None
    if raster.is_colour or mode == "raw" or alpha_averaged:
        return _converted(
            raster, resolution, origin, negate, occupied_thresh, free_thresh, mode, source, unknown
        )
    # Grey image, trinary or scale: keep the levels, only find the cut points.
    levels = np.subtract(255, raster.pixels, dtype=np.uint8) if negate else raster.pixels
    v = np.arange(256, dtype=np.float64)
    states = _occupancy_states((255.0 - v) / 255.0, occupied_thresh, free_thresh)
    free_levels = np.flatnonzero(states == PixelState.FREE)
    occ_levels = np.flatnonzero(states == PixelState.OCCUPIED)
    free_min = int(free_levels[0]) if free_levels.size else 256
    occupied_max = int(occ_levels[-1]) if occ_levels.size else -1
    if unknown is not None and unknown.any():
        if occupied_max + 1 < free_min:
            levels = levels.copy()
            levels[unknown] = (occupied_max + free_min) // 2  # OccupancyGrid.unknown_level
        else:  # no grey level is unknown with these thresholds: convert to canonical levels
            pixel_states = states[levels]
            pixel_states[unknown] = PixelState.UNKNOWN
            return OccupancyGrid(
                canonical_levels(pixel_states), resolution=resolution, origin=origin, source=source
            )
    return OccupancyGrid(
        levels,
        free_min=free_min,
        occupied_max=occupied_max,
        resolution=resolution,
        origin=origin,
        source=source,
    )


def _converted(
    raster: Raster,
    resolution: float,
    origin: Pose,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: MapMode,
    source: str,
    unknown: NDArray[np.bool_] | None,
) -> OccupancyGrid:
    """Colour, raw or trinary-with-alpha maps: classify every pixel by the mean of its channels
    through a look-up table, into canonical levels.

    As map_server does, trinary mode averages alpha in with the colour channels (a transparent
    white pixel is not free); the other modes average the colour channels only.
    """
    channels = [raster.pixels[..., i] for i in range(3)] if raster.is_colour else [raster.pixels]
    if mode == "trinary" and raster.alpha is not None:
        channels.append(raster.alpha)
    total = np.zeros(raster.pixels.shape[:2], dtype=np.uint16)
    for channel in channels:
        total += channel  # the sum keeps the mean exact: mean = total / len(channels)
    mean = np.arange(255 * len(channels) + 1, dtype=np.float64) / len(channels)
    if negate:
        mean = 255.0 - mean
    if mode == "raw":
        occupancy = np.where(mean <= 100.0, mean / 100.0, np.nan)  # NaN: neither test holds
    else:
        occupancy = (255.0 - mean) / 255.0
    states = _occupancy_states(occupancy, occupied_thresh, free_thresh)
    if mode == "raw":
        states[np.isnan(occupancy)] = PixelState.UNKNOWN
    pixel_states = states[total]
    if unknown is not None:
        pixel_states[unknown] = PixelState.UNKNOWN
    return OccupancyGrid(
        canonical_levels(pixel_states), resolution=resolution, origin=origin, source=source
    )
