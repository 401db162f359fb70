"""The state-of-charge picture of a history."""

from agvtwin.twin.events import MissionAssigned, StateReported
from agvtwin.twin.plots import HEIGHT, WIDTH, charge_curves, draw_charge


def test_charge_curves_follow_each_agvs_state_reports_and_draw_as_an_image() -> None:
    events = [
        StateReported(0.0, "a", 0, 0, 0, 0, 500.0, 0.0),
        MissionAssigned(1.0, "a", 1),
        StateReported(60.0, "b", 0, 0, 0, 0, 900.0, 0.0),
        StateReported(120.0, "a", 0, 0, 0, 0, 450.0, 0.0),
    ]
    curves = charge_curves(events)
    assert curves == {"a": [(0.0, 500.0), (120.0, 450.0)], "b": [(60.0, 900.0)]}
    img = draw_charge(curves, 1000.0, reserve=0.15)
    assert img.size == (WIDTH, HEIGHT)
    assert len(img.getcolors(maxcolors=4096) or []) > 3  # lines in colours, not a blank page
