"""Reading raster images (PGM, PNG and whatever else Pillow opens) into numpy arrays."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from agvtwin.errors import MapError
from agvtwin.floor.pnm import is_pgm, read_pgm


@dataclass(frozen=True)
class Raster:
    """Pixels of an image file: grey ``(h, w)`` or colour ``(h, w, 3)``, and alpha if present."""

    pixels: NDArray[np.uint8]
    alpha: NDArray[np.uint8] | None = None

    @property
    def is_colour(self) -> bool:
        """True when ``pixels`` has three channels."""
        return self.pixels.ndim == 3


def read_raster(path: Path) -> Raster:
    """Read an image file.

    Raises:
        MapError: if the file is missing, not an image, or truncated or corrupt.
    """
    path = Path(path)
    if not path.is_file():
        raise MapError(f"{path}: no such file")
    with open(path, "rb") as f:
        head = f.read(3)
    if is_pgm(head):
        return Raster(read_pgm(path))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                im.load()
                return _from_pillow(im, path)
    except UnidentifiedImageError:
        raise MapError(
            f"{path}: not an image agvtwin can read (use PGM, PNG, or a ROS map YAML)"
        ) from None
    except Image.DecompressionBombError:
        raise MapError(
            f"{path}: the image is larger than Pillow decodes safely; convert it to PGM, which "
            "agvtwin reads without that limit"
        ) from None
    except MapError:
        raise
    except Exception as exc:
        detail = f"{type(exc).__name__}: {exc}"
        raise MapError(f"{path}: truncated or corrupt image ({detail})") from None


def _from_pillow(im: Image.Image, path: Path) -> Raster:
    """Grey levels (or RGB) and alpha from a decoded Pillow image."""
    if im.mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
    if im.mode in ("1", "L"):
        return Raster(np.asarray(im.convert("L"), dtype=np.uint8))
    if im.mode == "LA":
        a = np.asarray(im)
        return Raster(np.ascontiguousarray(a[..., 0]), np.ascontiguousarray(a[..., 1]))
    if im.mode.startswith("I;16"):
        wide = np.asarray(im, dtype=np.uint32)
        return Raster(((wide * 255 + 32767) // 65535).astype(np.uint8))
    if im.mode in ("I", "F"):
        raise MapError(
            f"{path}: a 32-bit {'integer' if im.mode == 'I' else 'float'} image is not a map "
            "image; save the map as 8- or 16-bit grey PGM or PNG"
        )
    if im.mode == "RGBA":
        a = np.asarray(im)
        return Raster(np.ascontiguousarray(a[..., :3]), np.ascontiguousarray(a[..., 3]))
    return Raster(np.asarray(im.convert("RGB"), dtype=np.uint8))
