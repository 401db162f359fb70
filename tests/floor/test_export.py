import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import scipy.io
from PIL import Image
from scipy import sparse

from agvtwin.errors import ExportError
from agvtwin.floor.export import write_floor
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.model import FloorModel, FloorOptions, build_floor
from agvtwin.floor.movingai import read_movingai_map
from tests.conftest import zones_image


@pytest.fixture
def model() -> FloorModel:
    image = zones_image(["....#", ".#..#", "....#", "##..."])
    grid = OccupancyGrid(image, free_min=206, occupied_max=89, resolution=0.1, source="t.pgm")
    return build_floor(grid, FloorOptions(wait=2.0))


def test_npz_holds_h(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "h.npz")
    assert (sparse.load_npz(tmp_path / "h.npz") != model.graph.H).nnz == 0


def test_matrix_market_holds_h(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "h.mtx")
    assert np.array_equal(scipy.io.mmread(tmp_path / "h.mtx").toarray(), model.graph.H.toarray())


def test_graphml_holds_h_with_zone_attributes(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "g.graphml")
    g = nx.read_graphml(tmp_path / "g.graphml", node_type=int)
    assert g.number_of_nodes() == model.graph.n_free
    order = list(range(model.graph.n_zones))
    g.add_nodes_from(order)  # occupied zones: empty rows and columns
    h = nx.to_scipy_sparse_array(g, nodelist=order, weight="weight")
    assert np.array_equal(h.toarray(), model.graph.H.toarray())
    node = g.nodes[model.graph.index(0, 1)]
    assert (node["row"], node["col"]) == (0, 1)
    assert (node["x"], node["y"]) == pytest.approx(model.graph.centre(model.graph.index(0, 1)))


def test_json_has_summary_zones_and_edges(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "f.json")
    doc = json.loads((tmp_path / "f.json").read_text())
    assert doc["format"] == "agvtwin.floor/1"
    assert doc["summary"]["zones_free"] == len(doc["zones"]) == model.graph.n_free
    assert doc["edges"] == model.graph.edges().tolist()
    assert doc["summary"]["edges"] == len(doc["edges"])
    first = doc["zones"][0]
    assert {"index", "row", "col", "x", "y", "component"} <= first.keys()


def test_movingai_export_round_trips(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "z.map")
    text = (tmp_path / "z.map").read_text().splitlines()
    assert text[:4] == [
        "type octile",
        f"height {model.graph.shape[0]}",
        f"width {model.graph.shape[1]}",
        "map",
    ]
    back = read_movingai_map(tmp_path / "z.map")
    assert np.array_equal(back.free_mask(), model.graph.free)


def test_png_shows_the_grid(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "z.png")
    with Image.open(tmp_path / "z.png") as im:
        assert im.mode == "RGB" and im.width >= model.graph.shape[1] * 6


def test_unknown_suffix_and_missing_directory_raise(model: FloorModel, tmp_path: Path) -> None:
    with pytest.raises(ExportError, match="unknown output format"):
        write_floor(model, tmp_path / "g.xyz")
    with pytest.raises(ExportError, match="does not exist"):
        write_floor(model, tmp_path / "no" / "g.json")


def test_graphml_survives_quotes_in_the_map_name(model: FloorModel, tmp_path: Path) -> None:
    odd = build_floor(
        OccupancyGrid(model.grid.levels, 206, 89, 0.1, source='m&"x<y>.pgm'), FloorOptions()
    )
    write_floor(odd, tmp_path / "g.graphml")
    assert nx.read_graphml(tmp_path / "g.graphml").number_of_nodes() == odd.graph.n_free


def test_npz_keeps_the_name_it_was_given(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "H.NPZ")
    assert (tmp_path / "H.NPZ").is_file() and not (tmp_path / "H.NPZ.npz").exists()
    assert sparse.load_npz(tmp_path / "H.NPZ").shape == model.graph.H.shape


def test_matrix_market_is_stored_symmetric(model: FloorModel, tmp_path: Path) -> None:
    write_floor(model, tmp_path / "h.mtx")
    assert (tmp_path / "h.mtx").read_text().splitlines()[0].endswith("symmetric")
