from pathlib import Path

import numpy as np
import pytest

from agvtwin.errors import MapError
from agvtwin.floor.pnm import read_pgm, write_pgm


def test_binary_pgm_round_trips(tmp_path: Path) -> None:
    image = np.arange(60, dtype=np.uint8).reshape(6, 10)
    write_pgm(tmp_path / "a.pgm", image, comment="made by a test")
    assert np.array_equal(read_pgm(tmp_path / "a.pgm"), image)


def test_plain_pgm_with_comments_is_read(tmp_path: Path) -> None:
    (tmp_path / "a.pgm").write_text(
        "P2\n# a comment\n3 2\n# another\n255\n0 128 255\n1 2 3 # end\n"
    )
    assert read_pgm(tmp_path / "a.pgm").tolist() == [[0, 128, 255], [1, 2, 3]]


def test_sixteen_bit_pgm_is_scaled_to_eight_bits(tmp_path: Path) -> None:
    raw = np.array([[0, 32768, 65535]], dtype=">u2")
    (tmp_path / "a.pgm").write_bytes(b"P5\n3 1\n65535\n" + raw.tobytes())
    assert read_pgm(tmp_path / "a.pgm").tolist() == [[0, 128, 255]]


def test_small_maxval_is_scaled(tmp_path: Path) -> None:
    (tmp_path / "a.pgm").write_text("P2\n2 1\n1\n0 1\n")
    assert read_pgm(tmp_path / "a.pgm").tolist() == [[0, 255]]


@pytest.mark.parametrize(
    "content, message",
    [
        (b"P5\n10 10\n255\n" + bytes(50), "truncated PGM"),
        (b"P5\n10 10\n", "truncated PGM"),
        (b"P5\nten 10\n255\n", "corrupt PGM header"),
        (b"P5\n0 10\n255\n", "corrupt PGM header"),
        (b"P2\n3 1\n255\n1 2\n", "truncated PGM"),
        (b"P2\n3 1\n255\n1 x 3\n", "corrupt PGM"),
        (b"P2\n2 1\n100\n1 200\n", "exceeds maxval"),
        (b"GIF89a", "not a PGM"),
    ],
)
def test_bad_pgm_raises_map_error_naming_the_problem(
    tmp_path: Path, content: bytes, message: str
) -> None:
    (tmp_path / "bad.pgm").write_bytes(content)
    with pytest.raises(MapError, match=message):
        read_pgm(tmp_path / "bad.pgm")
