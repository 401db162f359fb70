from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from agvtwin.errors import MapError
from agvtwin.floor.domain import PixelState
from agvtwin.floor.readers import read_map
from tests.conftest import FREE, OCCUPIED, UNKNOWN, write_ros_map

F, X, U = PixelState.FREE, PixelState.OCCUPIED, PixelState.UNKNOWN


def test_map_server_thresholds_classify_grey_levels(tmp_path: Path) -> None:
    # p = (255 - v) / 255: 206 is the darkest free level (p = 0.192), 89 the lightest occupied.
    image = np.array([[FREE, 206, 205, UNKNOWN, 90, 89, OCCUPIED]], dtype=np.uint8)
    grid = read_map(write_ros_map(tmp_path, image))
    assert grid.states().tolist() == [[F, F, U, U, U, X, X]]
    assert (grid.free_min, grid.occupied_max) == (206, 89)


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    image = np.array([[0, 255, 128]], dtype=np.uint8)
    grid = read_map(write_ros_map(tmp_path, image, extra="").parent / "map.yaml")
    assert grid.states().tolist() == [[X, F, U]]
    text = (tmp_path / "map.yaml").read_text().replace("negate: 0", "negate: 1")
    (tmp_path / "map.yaml").write_text(text)
    assert read_map(tmp_path / "map.yaml").states().tolist() == [[F, X, U]]


def test_colour_png_is_averaged_over_rgb(tmp_path: Path) -> None:
    rgb = np.array([[[255, 255, 255], [0, 0, 0], [255, 255, 0], [255, 0, 0]]], dtype=np.uint8)
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "c.png")
    (tmp_path / "map.yaml").write_text("image: c.png\nresolution: 0.05\n")
    # means 255, 0, 170 (p = 0.33: unknown), 85 (p = 0.67: occupied)
    assert read_map(tmp_path / "map.yaml").states().tolist() == [[F, X, U, X]]


def test_scale_mode_makes_transparent_pixels_unknown(tmp_path: Path) -> None:
    rgba = np.array([[[255, 255, 255, 255], [255, 255, 255, 0], [0, 0, 0, 255]]], dtype=np.uint8)
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "a.png")
    (tmp_path / "map.yaml").write_text("image: a.png\nresolution: 0.05\nmode: scale\n")
    assert read_map(tmp_path / "map.yaml").states().tolist() == [[F, U, X]]
    # trinary averages alpha in, as map_server does: transparent white (mean 191.25) is unknown
    (tmp_path / "map.yaml").write_text("image: a.png\nresolution: 0.05\nmode: trinary\n")
    assert read_map(tmp_path / "map.yaml").states().tolist() == [[F, U, X]]


def test_grey_png_with_alpha_in_scale_mode_keeps_levels(tmp_path: Path) -> None:
    la = np.array([[[254, 255], [254, 10], [0, 255]]], dtype=np.uint8)
    Image.fromarray(la, mode="LA").save(tmp_path / "a.png")
    (tmp_path / "map.yaml").write_text("image: a.png\nresolution: 0.05\nmode: scale\n")
    assert read_map(tmp_path / "map.yaml").states().tolist() == [[F, U, X]]


def test_raw_mode_reads_percent_occupancy(tmp_path: Path) -> None:
    image = np.array([[0, 100, 50, 255]], dtype=np.uint8)
    Image.fromarray(image, mode="L").save(tmp_path / "r.png")
    (tmp_path / "map.yaml").write_text("image: r.png\nresolution: 0.05\nmode: raw\n")
    assert read_map(tmp_path / "map.yaml").states().tolist() == [[F, X, U, U]]


def test_image_path_is_relative_to_the_yaml(tmp_path: Path) -> None:
    (tmp_path / "maps").mkdir()
    write_ros_map(tmp_path / "maps", np.full((4, 4), FREE, dtype=np.uint8))
    grid = read_map(tmp_path / "maps" / "map.yaml")
    assert grid.width == 4 and grid.source.endswith("map.yaml")


@pytest.mark.parametrize("saved_as", ["/home/robot/maps/image.pgm", "C:\\maps\\image.pgm"])
def test_an_image_named_where_the_robot_saved_it_is_found_beside_the_yaml(
    tmp_path: Path, saved_as: str, caplog: pytest.LogCaptureFixture
) -> None:
    yaml_path = write_ros_map(tmp_path, np.full((4, 4), FREE, dtype=np.uint8))
    text = yaml_path.read_text().replace("image: image.pgm", f"image: '{saved_as}'")
    yaml_path.write_text(text)
    assert read_map(yaml_path).width == 4
    assert "using" in caplog.text and "image.pgm" in caplog.text
    (tmp_path / "image.pgm").unlink()
    with pytest.raises(MapError, match=r"nor does image\.pgm beside the YAML"):
        read_map(yaml_path)


def test_origin_is_the_lower_left_corner(tmp_path: Path) -> None:
    write_ros_map(tmp_path, np.full((10, 20), FREE, dtype=np.uint8), resolution=0.5)
    text = (tmp_path / "map.yaml").read_text().replace("[0.0, 0.0, 0.0]", "[-3.0, 2.0, 0.0]")
    (tmp_path / "map.yaml").write_text(text)
    grid = read_map(tmp_path / "map.yaml")
    x, y = grid.pixel_to_world(np.float64(10), np.float64(0))  # lower-left corner
    assert (float(x), float(y)) == (-3.0, 2.0)
    x, y = grid.pixel_to_world(np.float64(0), np.float64(20))  # upper-right corner
    assert (float(x), float(y)) == (7.0, 7.0)


def test_plain_image_needs_a_resolution(tmp_path: Path) -> None:
    Image.fromarray(np.full((4, 4), FREE, dtype=np.uint8)).save(tmp_path / "p.png")
    with pytest.raises(MapError, match="needs --resolution"):
        read_map(tmp_path / "p.png")
    assert read_map(tmp_path / "p.png", resolution=0.1).resolution == 0.1


@pytest.mark.parametrize(
    "yaml_text, message",
    [
        ("resolution: 0.05\n", "image: Field required"),
        ("image: m.pgm\n", "resolution: Field required"),
        ("image: m.pgm\nresolution: -1\n", "resolution: Input should be greater than 0"),
        ("image: m.pgm\nresolution: 0.05\norigin: [1]\n", "origin"),
        ("image: m.pgm\nresolution: 0.05\nnegate: 2\n", "negate must be 0 or 1"),
        ("image: m.pgm\nresolution: 0.05\nmode: fancy\n", "mode"),
        ("image: m.pgm\nresolution: 0.05\nfree_thresh: 0.9\n", "must not exceed occupied_thresh"),
        ("image: missing.pgm\nresolution: 0.05\n", "does not exist"),
        ("just a string\n", "not a ROS map YAML"),
        ("image: [unclosed\n", "not valid YAML"),
    ],
)
def test_bad_yaml_raises_map_error_naming_the_field(
    tmp_path: Path, yaml_text: str, message: str
) -> None:
    (tmp_path / "m.pgm").write_bytes(b"P5\n1 1\n255\n\xfe")
    (tmp_path / "map.yaml").write_text(yaml_text)
    with pytest.raises(MapError, match=message):
        read_map(tmp_path / "map.yaml")


def test_corrupt_and_truncated_png_raise_map_error(tmp_path: Path) -> None:
    Image.fromarray(np.full((64, 64), FREE, dtype=np.uint8)).save(tmp_path / "ok.png")
    data = (tmp_path / "ok.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(MapError, match="truncated or corrupt"):
        read_map(tmp_path / "cut.png", resolution=0.1)
    (tmp_path / "noise.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    with pytest.raises(MapError):
        read_map(tmp_path / "noise.png", resolution=0.1)
    (tmp_path / "text.png").write_text("hello")
    with pytest.raises(MapError, match="not an image"):
        read_map(tmp_path / "text.png", resolution=0.1)


def test_missing_file_and_directory_raise_map_error(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="no such file"):
        read_map(tmp_path / "nothing.yaml")
    with pytest.raises(MapError, match="is a directory"):
        read_map(tmp_path)


def test_aws_warehouse_map_reads_with_its_three_grey_levels(shared: Path) -> None:
    grid = read_map(shared / "maps/aws_small_warehouse/002/map.yaml")
    assert (grid.width, grid.height, grid.resolution) == (1536, 1504, 0.02)
    assert set(np.unique(grid.levels).tolist()) <= {0, 205, 254}
    states = grid.states()
    assert (states == F).sum() > 0.2 * states.size
    assert grid.origin.x == -10.0 and grid.origin.y == pytest.approx(-20.24)


def test_rotated_png_map_reads(shared: Path) -> None:
    grid = read_map(shared / "maps/aws_small_warehouse/005/map.yaml")
    assert (grid.width, grid.height) == (286, 423)
    assert (grid.states() == F).any()


def test_resolution_given_for_a_yaml_map_is_refused(tmp_path: Path) -> None:
    path = write_ros_map(tmp_path, np.full((4, 4), FREE, dtype=np.uint8))
    with pytest.raises(MapError, match="names its own resolution"):
        read_map(path, resolution=0.5)


@pytest.mark.parametrize("bad", ["nan", "inf", "0", "-1"])
def test_resolution_must_be_a_positive_finite_number(tmp_path: Path, bad: str) -> None:
    (tmp_path / "m.map").write_text("type octile\nheight 1\nwidth 1\nmap\n.\n")
    with pytest.raises(MapError, match="--resolution must be a number > 0"):
        read_map(tmp_path / "m.map", resolution=float(bad))


def test_yaml_with_non_finite_numbers_is_refused(tmp_path: Path) -> None:
    write_ros_map(tmp_path, np.full((2, 2), FREE, dtype=np.uint8))
    text = (tmp_path / "map.yaml").read_text().replace("[0.0, 0.0, 0.0]", "[0.0, 0.0, .nan]")
    (tmp_path / "map.yaml").write_text(text)
    with pytest.raises(MapError, match="origin"):
        read_map(tmp_path / "map.yaml")


def test_unreadable_file_is_a_map_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_ros_map(tmp_path, np.full((2, 2), FREE, dtype=np.uint8))

    def denied(_path: Path) -> None:
        raise PermissionError(13, "Permission denied", str(tmp_path / "image.pgm"))

    monkeypatch.setattr("agvtwin.floor.readers.read_ros_map", denied)
    with pytest.raises(MapError, match=r"image.pgm: cannot read \(Permission denied\)"):
        read_map(path)
