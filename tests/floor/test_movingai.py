from pathlib import Path

import pytest

from agvtwin.errors import MapError
from agvtwin.floor.movingai import read_movingai_map


def test_free_and_blocked_characters(tmp_path: Path) -> None:
    (tmp_path / "m.map").write_text("type octile\nheight 2\nwidth 4\nmap\n.GSE\n@OTW\n")
    grid = read_movingai_map(tmp_path / "m.map")
    assert grid.free_mask().tolist() == [[True] * 4, [False] * 4]
    assert grid.cells_are_zones and grid.resolution == 1.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("type octile\nheight 2\nwidth 2\nmap\n..\n", "truncated"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "row 1 has 2 cells"),
        ("type octile\nheight 1\nwidth 2\nmap\n.x\n", "unknown cell 'x'"),
        ("hello\n", "not a MovingAI map"),
        ("type octile\nheight two\nwidth 2\nmap\n..\n", "whole numbers"),
    ],
)
def test_malformed_map_raises(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "m.map").write_text(text)
    with pytest.raises(MapError, match=message):
        read_movingai_map(tmp_path / "m.map")
