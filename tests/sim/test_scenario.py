"""Scenario files: the shipped ones load and resolve; bad ones are refused with their path."""

from pathlib import Path

import pytest
import yaml

from agvtwin.sim.scenario import (
    ScenarioError,
    find_scenario,
    fleet_identities,
    load_scenario,
    resolve,
    shipped_scenarios,
)


def test_both_shipped_scenarios_resolve_to_runnable_setups() -> None:
    shipped = shipped_scenarios()
    assert {"example-factory", "aws-warehouse"} <= set(shipped)
    for name, agvs in [("example-factory", 8), ("aws-warehouse", 20)]:
        path = shipped[name]
        setup, options, _ = resolve(load_scenario(path), path.parent)
        assert len(setup.starts) == agvs and len(set(setup.starts)) == agvs
        assert setup.missions and options.duration == 3600
        for a, b in [*setup.stations.values(), *setup.starts]:
            assert setup.graph.free[a, b]


def test_overrides_resize_the_fleet_and_shorten_the_run() -> None:
    path = find_scenario("example-factory")
    setup, options, _ = resolve(load_scenario(path), path.parent, agvs=3, duration=60, seed=4)
    assert len(setup.starts) == 3 and options.duration == 60 and options.seed == 4
    assert all(m.release < 60 for m in setup.missions)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fleet: {count: 0}", "fleet.count: Input should be greater than or equal to 1"),
        ("fleet: {agv: {max_speed: -1}}", "fleet.agv.max_speed: Input should be greater than 0"),
        ("fleet: {speed: 2}", "fleet.speed: Extra inputs are not permitted"),
        ("stations: [{name: a}]", "stations[0]: Value error, give either zone"),
        ("stations: [{name: a, zone: [1, 1], x: 2}]", "stations[0]: Value error, give either"),
        ("dt: 0.5", "dt: Input should be less than or equal to 0.1"),
        ("missions: {per_hour: {a: {b: 1}}}", "unknown station(s): 'a' (missions.per_hour)"),
        ("- just a list", "a scenario is a YAML mapping"),
        ("fleet: {count: [", "not valid YAML"),
        (
            "fleet: {count: 3, vehicles: [{manufacturer: a, serial_number: b}]}",
            "count is 3, but 1 vehicles are listed",
        ),
        (
            "fleet: {vehicles: [{manufacturer: a, serial_number: b}, {manufacturer: a, "
            "serial_number: b}]}",
            "vehicles listed twice: a/b",
        ),
        (
            "fleet: {vehicles: [{manufacturer: a/b, serial_number: c}]}",
            "fleet.vehicles[0].manufacturer: String should match pattern",
        ),
        (
            "stations: [{name: a, zone: [1, 1], parameters: {loadType: [1]}}]",
            "stations[0].parameters.loadType",
        ),
    ],
)
def test_a_bad_scenario_names_what_is_wrong_and_where(tmp_path, text, message) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    assert message in str(info.value) and str(tmp_path / "s.yaml") in str(info.value)


def test_a_station_off_the_floor_is_refused(tmp_path) -> None:
    path = _write(tmp_path, "stations: [{name: wall, zone: [0, 27]}]")  # inside a wall
    with pytest.raises(ScenarioError, match="station 'wall' is in zone"):
        resolve(load_scenario(path), tmp_path)


def test_an_unknown_scenario_name_lists_the_shipped_ones() -> None:
    with pytest.raises(ScenarioError, match="example-factory"):
        find_scenario("no-such-scenario")


@pytest.mark.parametrize(
    ("twin", "obstacles", "message"),
    [
        ({"charging": {"reserve": 0.15, "target": 0.1}}, {}, "above reserve"),
        ({"state_interval": 5.0}, {}, "silent_after"),
        ({}, {"pallets": [{"zone": [1, 1], "appear": 100, "remove": 50}]}, "must come after"),
        ({"layers": ["first"]}, {}, "second layer always runs in the twin"),
        ({"layers": []}, {}, "cannot run in the twin"),
        ({"link": {"latency": -1}}, {}, "latency"),
    ],
)
def test_twin_settings_that_cannot_work_are_refused(tmp_path, twin, obstacles, message) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"twin": twin, "obstacles": obstacles}))
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)


def test_an_operator_action_names_one_of_block_or_unblock(tmp_path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"twin": {"operator": [{"at": 5, "block": [1, 1],
                                                           "unblock": [1, 1]}]}}))  # fmt: skip
    with pytest.raises(ScenarioError, match="either block"):
        load_scenario(path)


def test_a_resized_fleet_takes_the_charges_in_turn() -> None:
    path = find_scenario("factory-twin")
    setup, _, _ = resolve(load_scenario(path), path.parent, agvs=10)
    assert setup.charges == [0.17, 0.16, 0.19, 0.18, 0.7, 0.8, 0.6, 0.9, 0.17, 0.16]


def test_listed_vehicles_are_the_fleet_by_manufacturer_and_serial_number(tmp_path) -> None:
    path = _write(
        tmp_path,
        """
fleet:
  vehicles:
    - {manufacturer: acme, serial_number: SN-1}
    - {manufacturer: bolt, serial_number: SN-1}
    - {manufacturer: bolt, serial_number: SN-2, name: forklift-2}
""",
    )
    fleet = load_scenario(path).fleet
    names, pairs = fleet_identities(fleet)
    assert fleet.count == 3 and names == ["acme:SN-1", "bolt:SN-1", "forklift-2"]
    assert pairs == [("acme", "SN-1"), ("bolt", "SN-1"), ("bolt", "SN-2")]
    with pytest.raises(ScenarioError, match="lists 3 vehicles"):
        fleet_identities(fleet, count=5)
    assert fleet_identities(load_scenario(_write(tmp_path, "fleet: {count: 2}")).fleet) == (
        ["agv-1", "agv-2"],
        [(None, "agv-1"), (None, "agv-2")],
    )
