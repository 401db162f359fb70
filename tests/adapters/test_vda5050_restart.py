"""A master control started again on its history (agvtwin.adapters.vda5050.restart): the rule
that settles each vehicle's missions from its first states, a master replaced mid-run in
process, and ``serve --vda5050 --db`` killed with SIGKILL and started again, end to end:
every mission delivered once, none lost, none done twice."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import httpx

from agvtwin.adapters.vda5050.fleet import Vda5050Fleet
from agvtwin.adapters.vda5050.mosquitto import free_port, local_broker
from agvtwin.adapters.vda5050.orders import Headers
from agvtwin.adapters.vda5050.restart import (
    Settled,
    action_id,
    mission_action,
    new_order_id,
    run_stamp,
    takeover,
)
from agvtwin.adapters.vda5050.v2_1 import VERSION
from agvtwin.adapters.vda5050.v2_1.state import ActionState
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.app import master_control
from agvtwin.sim.scenario import find_scenario, load_scenario, resolve
from agvtwin.twin.events import (
    MissionAssigned,
    MissionFinished,
    PathPlanned,
    StateReported,
)
from agvtwin.twin.history import History
from agvtwin.twin.model import replay
from tests.adapters.conftest import need_mosquitto
from tests.adapters.test_vda5050_end_to_end import _agv_sim, _processes, _scenario, _wait
from tests.adapters.test_vda5050_fleet import DT, Floor, _floor

OLD = "lq3k9a0"
"""An earlier run's stamp."""
DOCKS = {"ws-1": (5, 4), "ws-2": (5, 11), "ws-4": (12, 4), "ws-5": (12, 11)}
"""The zones of the end-to-end scenario's stations."""


def _state(order: str, actions: dict[str, str], released: bool = False) -> object:
    """A state of agv-1 running ``order`` with these action ids and statuses."""
    v = Vehicle("agv-1", 4.5, -18.5, 0.0, "e2e", order_id=order)
    kinds = {a: (mission_action(a) or ("stateRequest", 0))[0] for a in actions}
    v.actions = {a: ActionState(action_id=a, action_type=kinds[a], action_status=s)
                 for a, s in actions.items()}  # fmt: skip
    if released:
        from agvtwin.adapters.vda5050.v2_1.order import Node

        v.nodes = [Node(node_id="zone-5-5", sequence_id=2, released=True, actions=[])]
    return v.state(Headers(VERSION, "agvtwin", "agv-1").next("state"))


def _history(*given: tuple[str, int]) -> list[object]:
    events: list[object] = [StateReported(1.0, "agv-1", 4.5, -18.5, 0.0, 0.0, 900.0, 3.0,
                                          (18, 4), 2)]  # fmt: skip
    events.append(PathPlanned(1.0, "agv-1", ((18, 4), (18, 5), (18, 6), (18, 7))))
    for agv, m in given:
        events.append(MissionAssigned(2.0, agv, m))
    return events


def test_order_and_action_ids_name_the_run_and_the_mission():
    stamp = run_stamp(1_760_000_000.123)
    assert stamp != run_stamp(1_760_000_000.124) and len(stamp) == 8
    order = new_order_id("agv-1", stamp, 3)
    assert mission_action(action_id(order, 4, "drop", 17)) == ("drop", 17)
    assert mission_action(action_id(order, 4, "charge", None)) is None
    t = takeover(_history(), [stamp])
    assert t.previous("agv-1", order)
    assert not t.previous("agv-1", new_order_id("agv-1", "other", 3))  # not of our runs
    assert not t.previous("agv-2", order) and not t.previous("agv-1", "agv-1-3")


def test_a_drop_finished_under_the_old_master_counts_as_delivered_once():
    order = new_order_id("agv-1", OLD, 2)
    t = takeover(_history(("agv-1", 7)), [OLD])
    state = _state(order, {action_id(order, 3, "pick", 7): "FINISHED",
                           action_id(order, 9, "drop", 7): "FINISHED"})  # fmt: skip
    assert t.settle("agv-1", state) == Settled(delivered=(7,))
    assert 7 in t.delivered
    assert t.settle("agv-1", state) == Settled()  # settled once: never delivered again


def test_a_picked_load_stays_with_its_vehicle_and_an_unpicked_mission_is_given_again():
    order = new_order_id("agv-1", OLD, 2)
    t = takeover(_history(("agv-1", 7), ("agv-1", 8)), [OLD])
    assert t.carried == {"agv-1": [7, 8]} and t.given() == {7, 8}
    state = _state(order, {action_id(order, 3, "pick", 7): "FINISHED",
                           action_id(order, 9, "drop", 7): "WAITING",
                           action_id(order, 12, "pick", 8): "WAITING"})  # fmt: skip
    assert t.settle("agv-1", state) == Settled(carried=7, again=(8,))


def test_a_vehicle_still_driving_the_old_base_is_waited_for_and_one_without_our_order_starts_anew():
    order = new_order_id("agv-1", OLD, 2)
    t = takeover(_history(("agv-1", 7)), [OLD])
    assert t.held["agv-1"] == [(18, 4), (18, 5), (18, 6)]  # where it stood, its base
    driving = _state(order, {action_id(order, 3, "pick", 7): "RUNNING"})
    assert t.settle("agv-1", driving) is None
    assert t.settle("agv-1", _state(order, {}, released=True)) is None
    assert t.zones_of(_state(order, {}, released=True)) == [(5, 5)]
    # a vehicle that restarted meanwhile knows no order of ours: what it had is given again
    assert t.settle("agv-1", _state("", {})) == Settled(again=(7,))


def test_a_mission_the_history_missed_is_read_from_the_vehicle():
    order = new_order_id("agv-1", OLD, 2)
    t = takeover(_history(), [OLD])  # killed before the assignment was recorded
    state = _state(order, {action_id(order, 3, "pick", 9): "FINISHED"})
    assert t.settle("agv-1", state) == Settled(carried=9)


# a master replaced mid-run, in process -------------------------------------------------------


def _carrying(floor: Floor) -> str | None:
    """A vehicle that carries a load and drives: picked up, not yet dropped."""
    for name, v in floor.vehicles.items():
        done = [mission_action(k) for k, s in v.actions.items() if s.action_status == "FINISHED"]
        picked = {m for kind, m in filter(None, done) if kind == "pick"}
        dropped = {m for kind, m in filter(None, done) if kind == "drop"}
        if picked - dropped and v.v > 0.1:
            return name
    return None


def _master_again(floor: Floor, events: list[object], runs: list[str]) -> Vda5050Fleet:
    """A new master on the same vehicles, from the events the old one recorded (as
    agvtwin.app.build_fleet does from a history)."""
    path = find_scenario("factory-twin")
    spec = load_scenario(path)
    setup, options, _ = resolve(spec, path.parent, duration=3600.0)
    tk = takeover(events, runs)
    snap = replay(events)
    names = list(floor.vehicles)
    starts = [snap.agvs[n].zone for n in names]
    kept = [m for m in setup.missions if m.id not in tk.delivered | tk.given()]
    control = master_control(replace(setup, starts=starts, missions=kept),
                             replace(options, start=snap.t), background=False)  # fmt: skip
    stations = {s.name: {} for s in spec.stations if s.kind != "charger"}
    fleet = Vda5050Fleet(control, names, spec.name, floor, clock=lambda: floor.t,
                         stations=stations)  # fmt: skip
    control.control.by_id.update({m.id: m for m in setup.missions})
    fleet.take_over(tk)
    return fleet


def test_a_master_started_again_mid_run_delivers_every_mission_once():
    floor = _floor()
    floor.run(60.0)
    while _carrying(floor) is None:  # killed while a vehicle carries a load
        floor.run(0.5)
    carrier = _carrying(floor)
    recorded = list(floor.events)
    given = {e.mission for e in recorded if isinstance(e, MissionAssigned)}
    old = floor.fleet
    for _ in range(40):  # 2 s without a master: the vehicles drive on, their states are lost
        floor.t += DT
        for v in floor.vehicles.values():
            v.step(DT)
    floor.fleet = _master_again(floor, recorded, [old.run])
    assert floor.fleet.now == recorded[-1].t  # the twin's time goes on from the history's
    for v in floor.vehicles.values():  # retained: the new master hears them at once
        floor.say(v, "factsheet")
    floor.run(400.0)
    finished = Counter(e.mission for e in floor.events if isinstance(e, MissionFinished))
    assert finished and max(finished.values()) == 1, "a mission was delivered twice"
    assert given <= set(finished), "a mission given before the restart was lost"
    carried = next(e.mission for e in reversed(recorded)
                   if isinstance(e, MissionAssigned) and e.agv == carrier)  # fmt: skip
    by = {e.mission: e.agv for e in floor.events if isinstance(e, MissionFinished)}
    assert by[carried] == carrier, "the load was not delivered by the vehicle carrying it"
    assert floor.out_of_order == 0, "events the twin would refuse: not in time order"
    assert floor.fleet.figures.unknown_orders == 0  # the old orders are recognised as ours
    assert floor.fleet.figures.contradicting == 0 and floor.fleet.figures.rejections == 0
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius
    replay(floor.events)  # the twin takes every event


# end to end: serve --vda5050 --db killed with SIGKILL and started again ----------------------


def test_serve_killed_with_sigkill_and_started_again_delivers_every_mission_once(
    tmp_path: Path,
) -> None:
    need_mosquitto()
    scenario = _scenario(tmp_path)
    port, web = free_port(), free_port()
    url = f"mqtt://127.0.0.1:{port}"
    db = tmp_path / "history.sqlite"
    api = f"http://127.0.0.1:{web}/api"

    def serve(log: str) -> subprocess.Popen[bytes]:
        return subprocess.Popen(
            [sys.executable, "-m", "agvtwin", "serve", str(scenario), "--vda5050", url,
             "--port", str(web), "--token", "t0ken", "--db", str(db)],
            stdout=(tmp_path / log).open("wb"), stderr=subprocess.STDOUT,
        )  # fmt: skip

    def missions() -> list[dict[str, object]]:
        return httpx.get(f"{api}/missions", timeout=5).json()

    def delivered() -> set[int]:
        return {int(m["id"]) for m in missions() if m["status"] == "delivered"}  # type: ignore[call-overload]

    def carrying() -> bool:  # a mission delivered, and an AGV under way with a load
        if not delivered():
            return False
        where = {int(m["id"]): m for m in missions()}  # type: ignore[call-overload]
        for a in httpx.get(f"{api}/agvs", timeout=5).json():
            m = where.get(a["mission"])
            if m is None or a["state"] != "moving" or not a["path"]:
                continue
            # its way ends at the destination, and it has left the origin: picked up
            at, to = tuple(a["path"][0]), tuple(a["path"][-1])
            if to == DOCKS[m["destination"]] and at != DOCKS[m["origin"]]:
                return True
        return False

    with _processes() as procs, local_broker(port):
        first = serve("serve-1.log")
        procs.append(first)
        procs.append(_agv_sim(url, scenario, "--serials", "agv-1,agv-2,agv-3"))
        _wait("three missions delivered, an AGV under way", carrying, 60)
        first.send_signal(signal.SIGKILL)
        first.wait()
        before = list(History(str(db)).events())
        replay(before)  # what was stored is whole
        given = {e.mission for e in before if isinstance(e, MissionAssigned)}
        killed_at = before[-1].t
        time.sleep(2.0)  # the vehicles drive on without a master
        again = serve("serve-2.log")
        procs.append(again)
        _wait("every mission given before the kill delivered, and one given after",
              lambda: given <= (done := delivered()) and done - given, 70)  # fmt: skip
    events = list(History(str(db)).events())
    assert events[: len(before)] == before  # nothing recorded was lost
    replay(events)  # the whole history applies, event by event: in time order
    assert min(e.t for e in events[len(before) :]) >= killed_at
    finished = Counter(e.mission for e in events if isinstance(e, MissionFinished))
    assert max(finished.values()) == 1, f"delivered twice: {finished.most_common(3)}"
    assert given <= set(finished), "a mission given before the kill was lost"
    info = History(str(db)).info()
    assert len(info["master_runs"]) == 2
    log = (tmp_path / "serve-2.log").read_text()
    assert "event rejected" not in log
    assert "which the master never sent it" not in log  # the old orders known as ours
