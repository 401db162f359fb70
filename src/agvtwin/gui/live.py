"""The running twin behind the page: a :class:`LiveRun` steps the twin and its fleet in a thread
of its own, in step with the wall clock times a speed (1x to 50x), and is the one way the web
server reads and steers it. Every read and every action holds :attr:`LiveRun.lock`, so a
request never sees the twin half-way through a step.

A :class:`Source` is what the page shows: a live run, or a recorded history played back
(:mod:`agvtwin.gui.replay`), which cannot be steered.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from agvtwin.adapters.vda5050.mqtt import Broker
from agvtwin.adapters.vda5050.orders import INTERFACE
from agvtwin.app import App, build, build_fleet
from agvtwin.errors import AgvtwinError, ParameterError
from agvtwin.floor.model import FloorModel
from agvtwin.gui.view import event_line
from agvtwin.sim.scenario import load_scenario
from agvtwin.twin.events import Event, Zone
from agvtwin.twin.history import History
from agvtwin.twin.model import TwinSnapshot
from agvtwin.twin.services import Kpis
from agvtwin.twin.vehicles import MissionInfo, Pose

log = logging.getLogger(__name__)

SPEEDS = (0.1, 50.0)
"""The slowest and fastest a run may go, times real time."""
EVENT_LOG = 1000
"""Events kept for the page's log (and ``GET /api/events``)."""
LIVE_CYCLE = 0.1
"""Seconds of twin cycle in a live run: the page gets new poses ten times a second."""


class ReadOnlyError(AgvtwinError):
    """An action on a source that cannot be steered (a replay)."""


class Source(Protocol):
    """What the web server shows: the floor, the twin at the current time, its clock."""

    @property
    def live(self) -> bool:
        """Whether it can be steered (a live run) or not (a replay)."""
        ...

    @property
    def floor(self) -> FloorModel:
        """The floor model."""
        ...

    @property
    def stations(self) -> Mapping[str, Zone]:
        """Every station's zone, by name."""
        ...

    @property
    def chargers(self) -> Sequence[str]:
        """The stations that charge."""
        ...

    @property
    def battery_wh(self) -> float:
        """The AGVs' battery."""
        ...

    @property
    def names(self) -> Sequence[str]:
        """The AGVs, in the order of the stream."""
        ...

    @property
    def lock(self) -> threading.RLock:
        """Held while reading or acting."""
        ...

    def clock(self) -> dict[str, Any]:
        """Time, speed, paused, the speed achieved, start and end."""
        ...

    def view(self) -> tuple[TwinSnapshot, list[Pose], list[tuple[str, Zone, Zone]]]:
        """The twin now, every AGV's pose now, the paper planner's waiting AGVs."""
        ...

    def events_after(self, seq: int) -> list[dict[str, Any]]:
        """Log lines of the events after number ``seq``."""
        ...

    def summary(self) -> dict[str, Any]:
        """The twin's and its services' figures."""
        ...

    def missions(self) -> list[MissionInfo]:
        """The missions released so far."""
        ...

    def heat(self) -> Mapping[Zone, float]:
        """AGV-seconds per zone so far."""
        ...

    def set_speed(self, speed: float) -> None:
        """Run at ``speed`` times real time."""
        ...

    def set_paused(self, paused: bool) -> None:
        """Stop the clock, or let it run again."""
        ...

    def seek(self, t: float) -> None:
        """Go to time ``t`` (a replay only)."""
        ...

    def start(self) -> None:
        """Start the clock's thread."""
        ...

    def stop(self) -> None:
        """Stop it."""
        ...

    def block(self, zone: Zone, blocked: bool) -> None:
        """Close a zone (or open it); raises :class:`ReadOnlyError` on a replay and
        :class:`~agvtwin.errors.UnchangedError` (storing nothing) when it is so already."""
        ...

    def add_mission(self, origin: str, destination: str) -> int:
        """A mission released now; returns its id."""
        ...

    def pause_agv(self, agv: str, paused: bool) -> None:
        """Stop an AGV where it is, or let it go on (UnchangedError when it is so already)."""
        ...

    def charge(self, agv: str) -> None:
        """Send an AGV to charge (UnchangedError when it charges, goes to, or is to already)."""
        ...


def check_speed(speed: float) -> float:
    """``speed`` if it lies within :data:`SPEEDS`.

    Raises:
        ParameterError: otherwise.
    """
    lo, hi = SPEEDS
    if not lo <= speed <= hi:
        raise ParameterError(f"speed must be between {lo:g}x and {hi:g}x real time, got {speed:g}")
    return speed


def live_run(
    scenario: Path,
    speed: float = 1.0,
    duration: float | None = None,
    agvs: int | None = None,
    planner: str | None = None,
    seed: int | None = None,
    history: History | None = None,
    broker: Broker | None = None,
    interface: str = INTERFACE,
) -> LiveRun:
    """A live run of a scenario file, its twin stepping every :data:`LIVE_CYCLE` seconds
    (not started yet: :meth:`LiveRun.start`): the simulated fleet, or with ``broker`` the
    VDA 5050 fleet there."""
    spec = load_scenario(scenario)
    spec = spec.model_copy(update={"twin": spec.twin.model_copy(update={"cycle": LIVE_CYCLE})})
    if broker is not None:
        app = build_fleet(spec, scenario.parent, broker, agvs, duration, seed, planner, history,
                          interface)  # fmt: skip
        return LiveRun(app, 1.0)
    return LiveRun(build(spec, scenario.parent, agvs, duration, seed, planner, history), speed)


class LiveRun:
    """A twin and its simulated fleet running live.

    Args:
        app: the wired-up run (:func:`agvtwin.app.build`).
        speed: times real time at the start.
    """

    live = True

    def __init__(self, app: App, speed: float = 1.0) -> None:
        self.app = app
        self.twin = app.twin
        self.floor = app.floor
        self.stations = app.setup.stations
        self.chargers = sorted(app.twin.chargers)
        self.battery_wh = app.setup.params.battery_wh
        self.real = app.sim is None
        """A real fleet: it runs in real time (no speed, no pause of the whole twin)."""
        self.names = list(app.adapter.names)
        self.lock = threading.RLock()
        self.speed = check_speed(speed)
        self.paused = False
        self.achieved = 0.0
        self._events: deque[dict[str, Any]] = deque(maxlen=EVENT_LOG)
        self._seq = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._anchor = (time.monotonic(), app.adapter.now)
        self.error: str | None = None
        app.twin.subscribe(self._on_events)

    # the clock ------------------------------------------------------------------------------

    def start(self) -> None:
        """Start stepping in a daemon thread."""
        self.app.opened()
        self._thread = threading.Thread(target=self._run, name="agvtwin-live", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop stepping and wait for the thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.app.closed()

    @property
    def ended(self) -> bool:
        """Whether the run reached the end of its duration."""
        return self.app.adapter.now >= self.app.options.duration - 1e-9

    def _run(self) -> None:
        window = (time.monotonic(), self.app.adapter.now)
        while not self._stop.is_set():
            with self.lock:
                if self.paused or self.ended:
                    due = False
                elif self.real:  # its clock is the wall clock: a step every cycle
                    due = time.monotonic() - self._anchor[0] >= LIVE_CYCLE
                    if due:
                        self._reanchor()
                else:
                    wall0, sim0 = self._anchor
                    due = self.app.adapter.now < sim0 + (time.monotonic() - wall0) * self.speed
                if due:
                    try:
                        self.twin.step()
                    except Exception as exc:  # the page shows it; the log has the traceback
                        self.error = f"{type(exc).__name__}: {exc}"
                        self.paused = True
                        log.exception("the live run stopped")
                        return
            now = time.monotonic()
            if now - window[0] >= 1.0:
                with self.lock:
                    self.achieved = (self.app.adapter.now - window[1]) / (now - window[0])
                    window = (now, self.app.adapter.now)
            if not due:
                self._idle()

    def _idle(self) -> None:
        """Wait a little for the next step; a real fleet's states are taken in as they
        arrive meanwhile, so the twin does not lag them by up to a cycle."""
        live = self.real and not (self.paused or self.ended)
        arrived = getattr(self.app.adapter, "arrived", None) if live else None
        if arrived is None:
            time.sleep(0.005)
            return
        left = LIVE_CYCLE - (time.monotonic() - self._anchor[0])
        if arrived.wait(timeout=max(0.0, min(left, 0.05))):
            with self.lock:
                if self.paused:
                    return
                try:
                    self.twin.take_in()
                except Exception as exc:  # as a failed step: shown, logged, stopped
                    self.error = f"{type(exc).__name__}: {exc}"
                    self.paused = True
                    log.exception("the live run stopped")

    def _reanchor(self) -> None:
        self._anchor = (time.monotonic(), self.app.adapter.now)

    def clock(self) -> dict[str, Any]:
        """See :meth:`Source.clock`."""
        with self.lock:
            return {
                "t": round(self.app.adapter.now, 2),
                "speed": self.speed,
                "paused": self.paused,
                "achieved": round(self.achieved, 2),
                "start": self.app.options.start,
                "end": self.app.options.duration,
                "ended": self.ended,
                "live": True,
                "error": self.error,
            }

    def set_speed(self, speed: float) -> None:
        """See :meth:`Source.set_speed`."""
        with self.lock:
            self._running()
            self._simulated("other speed")
            self.speed = check_speed(speed)
            self._reanchor()

    def set_paused(self, paused: bool) -> None:
        """See :meth:`Source.set_paused`."""
        with self.lock:
            self._running()
            self._simulated("pause of the whole twin")
            self.paused = paused
            self._reanchor()

    def _simulated(self, what: str) -> None:
        if self.real:
            raise AgvtwinError(f"a real fleet runs in real time: no {what} (pause AGVs one by one)")

    def _running(self) -> None:
        if self.error is not None:
            raise AgvtwinError(f"the run stopped ({self.error}): restart agvtwin serve")

    def seek(self, t: float) -> None:
        """A live run cannot go back or forth in time."""
        raise ReadOnlyError("a live run cannot seek: open a recorded history with --replay")

    # reading ------------------------------------------------------------------------------

    def view(self) -> tuple[TwinSnapshot, list[Pose], list[tuple[str, Zone, Zone]]]:
        """See :meth:`Source.view`."""
        with self.lock:
            adapter = self.app.adapter
            return self.twin.snapshot, adapter.poses(), adapter.waiting()

    def _on_events(self, snapshot: TwinSnapshot, events: list[Event]) -> None:
        for e in events:
            self._seq += 1
            line = event_line(self._seq, e)
            if line is not None:
                self._events.append(line)

    def events_after(self, seq: int) -> list[dict[str, Any]]:
        """See :meth:`Source.events_after`."""
        with self.lock:
            return [e for e in self._events if e["seq"] > seq]

    def summary(self) -> dict[str, Any]:
        """See :meth:`Source.summary`."""
        with self.lock:
            out = self.twin.summary()
            fleet = getattr(self.app.adapter, "summary", None)  # a real fleet's figures
            if fleet is not None:
                out["fleet"] = fleet()
            return out

    def missions(self) -> list[MissionInfo]:
        """See :meth:`Source.missions`."""
        with self.lock:
            return self.app.adapter.missions()

    def heat(self) -> Mapping[Zone, float]:
        """See :meth:`Source.heat`."""
        with self.lock:
            kpis = next((s for s in self.twin.services if isinstance(s, Kpis)), None)
            return dict(kpis.present) if kpis is not None else {}

    # acting ------------------------------------------------------------------------------

    def block(self, zone: Zone, blocked: bool) -> None:
        """Close a zone to AGVs (or open it again); the fleet replans. One blocked already
        (or not blocked) is refused: :class:`~agvtwin.errors.UnchangedError`."""
        with self.lock:
            self._running()
            if blocked:
                self.twin.block(zone, strict=True)
            else:
                self.twin.unblock(zone, strict=True)

    def add_mission(self, origin: str, destination: str) -> int:
        """A mission between two stations, released now."""
        with self.lock:
            self._running()
            return self.twin.add_mission(origin, destination)

    def pause_agv(self, agv: str, paused: bool) -> None:
        """Stop an AGV where it is, or let it go on."""
        with self.lock:
            self._running()
            self.twin.pause(agv, paused)

    def charge(self, agv: str) -> None:
        """Send an AGV to charge (after its mission, if it has one)."""
        with self.lock:
            self._running()
            self.twin.charge(agv)
