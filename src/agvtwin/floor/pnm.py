"""Reading and writing PGM images (P2 plain and P5 binary, 8 or 16 bits).

ROS map_saver writes maps as P5 PGM. Our own reader is one ``numpy.fromfile`` after the header,
so a 64-megapixel map loads at the speed of the disk cache, and it tells a truncated file from a
good one by its size before it reads anything.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import MapError

_WHITESPACE = b" \t\r\n\v\f"
_MAX_HEADER = 1 << 20  # comments included; real headers are a few dozen bytes


def is_pgm(head: bytes) -> bool:
    """True when the first bytes of a file are a PGM magic number."""
    return head[:2] in (b"P2", b"P5") and (
        len(head) < 3 or head[2:3] in (b"#",) or head[2:3].isspace()
    )


def _header(data: bytes, path: Path) -> tuple[bytes, list[int], int]:
    """Parse magic, width, height and maxval; return them and the offset of the raster."""
    magic = data[:2]
    tokens: list[int] = []
    pos = 2
    while len(tokens) < 3:
        while pos < len(data) and data[pos : pos + 1] in _WHITESPACE:
            pos += 1
        if pos < len(data) and data[pos : pos + 1] == b"#":
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
            continue
        start = pos
        while pos < len(data) and data[pos : pos + 1] not in _WHITESPACE + b"#":
            pos += 1
        if start == pos:
            raise MapError(f"{path}: truncated PGM header (expected width, height and maxval)")
        try:
            tokens.append(int(data[start:pos]))
        except ValueError:
            raise MapError(
                f"{path}: corrupt PGM header: {data[start:pos][:20]!r} is not a number"
            ) from None
    if pos >= len(data) and magic == b"P5":
        raise MapError(f"{path}: truncated PGM: the header ends without pixel data")
    return magic, tokens, pos + 1  # exactly one whitespace byte follows maxval


def read_pgm(path: Path) -> NDArray[np.uint8]:
    """Read a PGM file as an 8-bit grey image, row 0 at the top.

    Images with a maxval other than 255 (16-bit maps, or fewer grey levels) are scaled to 0..255.

    Raises:
        MapError: if the file is not a PGM, its header is corrupt or its data is truncated.
    """
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(min(size, _MAX_HEADER))
    if not is_pgm(head):
        raise MapError(f"{path}: not a PGM image (it does not start with P2 or P5)")
    magic, (width, height, maxval), offset = _header(head, path)
    if width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise MapError(
            f"{path}: corrupt PGM header: size {width}x{height}, maxval {maxval} "
            "(need a positive size and 0 < maxval < 65536)"
        )
    count = width * height
    if magic == b"P5":
        itemsize = 1 if maxval < 256 else 2
        expected = offset + count * itemsize
        if size < expected:
            raise MapError(
                f"{path}: truncated PGM: {width}x{height} pixels need {expected} bytes, "
                f"the file has {size}"
            )
        dtype = np.dtype(np.uint8) if itemsize == 1 else np.dtype(">u2")
        raw = np.fromfile(path, dtype=dtype, count=count, offset=offset)
    else:
        raw = _read_plain(path, offset, count, width, height)
    if (maxval < 255 or raw.dtype != np.uint8) and raw.max(initial=0) > maxval:
        raise MapError(f"{path}: corrupt PGM: a pixel value exceeds maxval {maxval}")
    image = raw.reshape(height, width)
    if maxval == 255 and image.dtype == np.uint8:
        return np.asarray(image, dtype=np.uint8)
    scaled = (image.astype(np.uint32) * 255 + maxval // 2) // maxval
    return scaled.astype(np.uint8)


def _read_plain(path: Path, offset: int, count: int, width: int, height: int) -> NDArray[np.int64]:
    """The raster of a P2 (ASCII) PGM, comments allowed."""
    text = Path(path).read_bytes()[offset - 1 :]
    lines = [line.split(b"#", 1)[0] for line in text.splitlines()]
    try:
        values = np.array(b" ".join(lines).split(), dtype=np.int64)
    except ValueError:
        raise MapError(
            f"{path}: corrupt PGM: the pixel data holds something that is not a number"
        ) from None
    if values.size < count:
        raise MapError(
            f"{path}: truncated PGM: {width}x{height} pixels expected, found {values.size} values"
        )
    if values.min(initial=0) < 0:
        raise MapError(f"{path}: corrupt PGM: negative pixel value")
    return values[:count]


def write_pgm(path: Path, image: NDArray[np.uint8], comment: str = "") -> None:
    """Write an 8-bit grey image as a binary (P5) PGM."""
    if image.dtype != np.uint8 or image.ndim != 2:
        raise ValueError("write_pgm needs a 2-D uint8 array")
    header = b"P5\n"
    if comment:
        header += b"# " + comment.encode() + b"\n"
    header += f"{image.shape[1]} {image.shape[0]}\n255\n".encode()
    with open(path, "wb") as f:
        f.write(header)
        f.write(np.ascontiguousarray(image).tobytes())
