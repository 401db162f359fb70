import numpy as np

from agvtwin.floor.example import example_map_path
from agvtwin.floor.grid import grid_from_free
from agvtwin.floor.model import build_floor, load_floor
from agvtwin.floor.render import MARGIN_ZONES, render_floor


def test_picture_has_whole_pixels_per_zone_and_a_margin() -> None:
    model = load_floor(example_map_path())
    n, m = model.graph.shape
    im = render_floor(model, max_side=600)
    per_zone = 600 // (max(n, m) + 2 * MARGIN_ZONES)
    assert im.width == (m + 2 * MARGIN_ZONES) * per_zone
    body = np.asarray(im)[22:]  # below the title line
    assert body.shape[0] == (n + 2 * MARGIN_ZONES) * per_zone
    # a free zone is tinted green, a blocked one red
    free = model.graph.index(0, 0)
    a, b = model.graph.zone(free)
    y, x = (a + MARGIN_ZONES) * per_zone + per_zone // 2, (b + MARGIN_ZONES) * per_zone + 3
    r, g, _ = body[y, x]
    assert g > r
    blocked = np.argwhere(~model.graph.free)[0]
    y = (blocked[0] + MARGIN_ZONES) * per_zone + per_zone // 2
    x = (blocked[1] + MARGIN_ZONES) * per_zone + per_zone // 2
    r, g, _ = body[y, x]
    assert r > g


def test_big_grids_are_drawn_within_the_size_limit() -> None:
    rng = np.random.default_rng(0)
    model = build_floor(grid_from_free(rng.random((2500, 1800)) < 0.8))
    im = render_floor(model, max_side=800)
    assert max(im.width, im.height - 22) <= 800
