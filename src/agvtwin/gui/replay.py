"""A recorded twin history played back in the page: the same view as a live run, with a time
slider instead of controls (an incident examined after the fact).

The history's events are read once; snapshots every :data:`CHECKPOINT` seconds of twin time
make seeking quick: the twin at time T is the checkpoint before T with the events up to T
applied (the pure reducer: the same twin the live run had).
"""

from __future__ import annotations

import bisect
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

from agvtwin.floor.model import FloorModel
from agvtwin.gui.live import ReadOnlyError, check_speed
from agvtwin.gui.view import event_line
from agvtwin.sim.scenario import ScenarioError, find_scenario, load_scenario, resolve
from agvtwin.twin.events import Event, StateReported, Zone
from agvtwin.twin.history import History, HistoryError
from agvtwin.twin.model import TwinSnapshot, apply
from agvtwin.twin.vehicles import MissionInfo, Pose

CHECKPOINT = 10.0
"""Seconds of twin time between stored snapshots."""
LOG_BACK = 200
"""Log lines shown when the page jumps to a time."""


def replay_run(db: str, scenario: str, speed: float = 1.0) -> ReplayRun:
    """A replay of the history ``db`` on the floor of the scenario it names (or, when that is
    not a shipped one, of ``scenario``: a name or a file).

    Raises:
        HistoryError: when the history cannot be read or holds no events.
    """
    history = History(db, create=False)
    try:
        events = list(history.events())
        info = history.info()
    finally:
        history.close()
    if not events:
        raise HistoryError(f"{db}: the history holds no events yet")
    try:
        path = find_scenario(str(info.get("scenario", scenario)))
    except ScenarioError:  # a scenario file of its own: the caller names it
        path = find_scenario(scenario)
    spec = load_scenario(path)
    setup, _, floor = resolve(spec, path.parent)
    chargers = [s.name for s in spec.stations if s.kind == "charger"]
    return ReplayRun(events, floor, setup.stations, chargers, setup.params.battery_wh, speed)


class ReplayRun:
    """A history played back at a speed.

    Args:
        events: the history's events, in order.
        floor: the floor model the run was on.
        stations: its stations' zones; ``chargers`` the charging ones.
        battery_wh: the AGVs' battery.
        speed: times real time at the start.
    """

    live = False

    def __init__(
        self,
        events: Sequence[Event],
        floor: FloorModel,
        stations: Mapping[str, Zone],
        chargers: Sequence[str],
        battery_wh: float,
        speed: float = 1.0,
    ) -> None:
        self.events = list(events)
        self.floor, self.stations, self.chargers = floor, stations, list(chargers)
        self.battery_wh = battery_wh
        self.lock = threading.RLock()
        self.speed = check_speed(speed)
        self.paused = False
        self.start_t = self.events[0].t if self.events else 0.0
        self.end_t = self.events[-1].t if self.events else 0.0
        self._checkpoints: list[tuple[float, int, TwinSnapshot]] = []
        snapshot, next_at = TwinSnapshot(), self.start_t
        for k, e in enumerate(self.events):
            if e.t >= next_at:
                self._checkpoints.append((e.t, k, snapshot))
                next_at = e.t + CHECKPOINT
            snapshot = apply(snapshot, e)
        self._times = [c[0] for c in self._checkpoints]
        self.names = sorted(snapshot.agvs)
        self.t = self.start_t
        self._snapshot, self._applied = TwinSnapshot(), 0
        self._anchor = (time.monotonic(), self.t)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._moved_back = 0  # counts jumps back in time: the page clears its log then

    def start(self) -> None:
        """Start the playback clock."""
        self._thread = threading.Thread(target=self._run, name="agvtwin-replay", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            with self.lock:
                if not self.paused and self.t < self.end_t:
                    wall0, t0 = self._anchor
                    self._go_to(min(self.end_t, t0 + (time.monotonic() - wall0) * self.speed))
            time.sleep(0.05)

    def _go_to(self, t: float) -> None:
        """Move the snapshot to time ``t`` (forwards by applying events, backwards from the
        checkpoint before it)."""
        if t < self.t - 1e-9:
            k = max(0, bisect.bisect_right(self._times, t) - 1)
            if self._checkpoints:
                _, self._applied, self._snapshot = self._checkpoints[k]
            self._moved_back += 1
        snapshot, k = self._snapshot, self._applied
        while k < len(self.events) and self.events[k].t <= t + 1e-9:
            snapshot = apply(snapshot, self.events[k])
            k += 1
        self._snapshot, self._applied, self.t = snapshot, k, t

    def clock(self) -> dict[str, Any]:
        """Time, speed, paused, and the history's first and last times."""
        with self.lock:
            return {
                "t": round(self.t, 2), "speed": self.speed, "paused": self.paused,
                "achieved": 0.0 if self.paused else self.speed, "start": self.start_t,
                "end": self.end_t, "ended": self.t >= self.end_t, "live": False,
                "error": None, "rewound": self._moved_back,
            }  # fmt: skip

    def set_speed(self, speed: float) -> None:
        """Play at ``speed`` times real time."""
        with self.lock:
            self.speed = check_speed(speed)
            self._anchor = (time.monotonic(), self.t)

    def set_paused(self, paused: bool) -> None:
        """Stop playing, or play on."""
        with self.lock:
            self.paused = paused
            self._anchor = (time.monotonic(), self.t)

    def seek(self, t: float) -> None:
        """Jump to time ``t`` (clamped to the history)."""
        with self.lock:
            self._go_to(min(max(t, self.start_t), self.end_t))
            self._anchor = (time.monotonic(), self.t)

    def view(self) -> tuple[TwinSnapshot, list[Pose], list[tuple[str, Zone, Zone]]]:
        """The twin at the playback time; poses as last reported."""
        with self.lock:
            snap = self._snapshot
            agvs = [snap.agvs[n] for n in self.names if n in snap.agvs]
            return snap, [Pose(a.id, a.x, a.y, a.yaw, a.speed) for a in agvs], []

    def events_after(self, seq: int) -> list[dict[str, Any]]:
        """Log lines of the events applied after number ``seq`` (the last :data:`LOG_BACK`
        at most)."""
        with self.lock:
            first = max(seq, self._applied - LOG_BACK)
            lines = (event_line(k + 1, self.events[k]) for k in range(first, self._applied))
            return [line for line in lines if line is not None]

    def summary(self) -> dict[str, Any]:
        """No services ran in a replay: the figures are in the history's events."""
        return {}

    def missions(self) -> list[MissionInfo]:
        """A history does not record missions before they are assigned."""
        return []

    def heat(self) -> Mapping[Zone, float]:
        """AGV-seconds per zone up to the playback time, from the state reports."""
        with self.lock:
            present: dict[Zone, float] = {}
            last: dict[str, tuple[float, Zone | None]] = {}
            for e in self.events[: self._applied]:
                if isinstance(e, StateReported):
                    before = last.get(e.agv)
                    if before is not None and before[1] is not None:
                        present[before[1]] = present.get(before[1], 0.0) + e.t - before[0]
                    last[e.agv] = (e.t, e.zone)
            return present

    # a replay cannot be steered --------------------------------------------------------------

    def block(self, zone: Zone, blocked: bool) -> None:
        """Refused."""
        raise ReadOnlyError("a replay shows what happened: it cannot be steered")

    def add_mission(self, origin: str, destination: str) -> int:
        """Refused."""
        raise ReadOnlyError("a replay shows what happened: it cannot be steered")

    def pause_agv(self, agv: str, paused: bool) -> None:
        """Refused."""
        raise ReadOnlyError("a replay shows what happened: it cannot be steered")

    def charge(self, agv: str) -> None:
        """Refused."""
        raise ReadOnlyError("a replay shows what happened: it cannot be steered")
