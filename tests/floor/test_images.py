import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from agvtwin.errors import MapError
from agvtwin.floor.images import read_raster


def test_sixteen_bit_png_is_scaled_to_eight_bits(tmp_path: Path) -> None:
    Image.fromarray(np.array([[0, 32768, 65535]], dtype=np.uint16)).save(tmp_path / "w.png")
    raster = read_raster(tmp_path / "w.png")
    assert raster.pixels.tolist() == [[0, 128, 255]] and raster.alpha is None


def test_palette_png_becomes_colour(tmp_path: Path) -> None:
    im = Image.fromarray(np.array([[0, 1]], dtype=np.uint8), mode="P")
    im.putpalette([255, 255, 255, 0, 0, 0])
    im.save(tmp_path / "p.png")
    raster = read_raster(tmp_path / "p.png")
    assert raster.is_colour and raster.pixels[0].tolist() == [[255, 255, 255], [0, 0, 0]]


def test_thirty_two_bit_images_are_refused(tmp_path: Path) -> None:
    Image.fromarray(np.array([[0, 5, 10]], dtype=np.int32)).save(tmp_path / "i.tif")
    with pytest.raises(MapError, match="32-bit integer image is not a map image"):
        read_raster(tmp_path / "i.tif")


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def test_png_claiming_an_enormous_size_is_refused_not_allocated(tmp_path: Path) -> None:
    header = struct.pack(">IIBBBBB", 200_000, 200_000, 8, 0, 0, 0, 0)
    data = b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", header) + _png_chunk(b"IEND", b"")
    (tmp_path / "bomb.png").write_bytes(data)
    with pytest.raises(MapError, match="convert it to PGM"):
        read_raster(tmp_path / "bomb.png")


def test_corrupt_bmp_is_a_map_error(tmp_path: Path) -> None:
    Image.fromarray(np.zeros((8, 8), dtype=np.uint8)).save(tmp_path / "ok.bmp")
    data = bytearray((tmp_path / "ok.bmp").read_bytes())
    data[18:26] = b"\xff" * 8  # width and height fields
    (tmp_path / "bad.bmp").write_bytes(bytes(data))
    with pytest.raises(MapError):
        read_raster(tmp_path / "bad.bmp")
