"""A master control started again on its history: what it takes over from the one before it.

A master that was killed (SIGKILL, a power cut) leaves vehicles that go on without it: each
drives the base the dead master released to it (VDA 5050: a released base cannot be taken
back) and does the ``pick`` and ``drop`` actions on it, then stands at its end and waits. The
history holds what the twin recorded up to the kill: the missions delivered
(:class:`~agvtwin.twin.events.MissionFinished`), those given to a vehicle and not yet
delivered, where each vehicle stood and how many zones ahead were released to it.

The new master does not adopt the old orders (it would have to rebuild their plans, zone
queues and stitching from a state message); it lets each vehicle finish the base it runs
(the zones of that base stay closed to the others meanwhile), and once the vehicle stands
with no action running, the outcome of each mission it had is final and read from its
``actionStates``, whose ids name the mission (:func:`action_id`):

- its ``drop`` FINISHED: the mission is delivered (recorded now, if the dead master had not);
- its ``pick`` FINISHED and not its drop: the vehicle carries the load; the mission stays
  with it, on to its destination;
- else (never picked, or the vehicle has no order of ours: it restarted meanwhile): the
  mission is given again, to whichever vehicle the dispatch picks.

Then the rest of the old order (its horizon) is cancelled and the vehicle gets a new order
where it stands. A mission delivered is never given again, and one picked up stays on its
vehicle: each is delivered once. Order ids carry a stamp of the master's run
(:func:`run_stamp`), noted in the history, so that a vehicle's order of an earlier run is
recognised as ours and never confused with the new master's orders.

Pure: :func:`settle` is given a state and says what to do; the fleet
(:mod:`~agvtwin.adapters.vda5050.fleet`) does it.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Collection, Iterable
from dataclasses import dataclass, field

from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.twin.events import (
    Event,
    MissionAssigned,
    MissionFinished,
    MissionWithdrawn,
    PathPlanned,
    PauseChanged,
    StateReported,
    Zone,
)

log = logging.getLogger(__name__)

GOING_ON = ("INITIALIZING", "RUNNING", "PAUSED")
"""Statuses of an action under way (WAITING ones on the horizon never start: not released)."""
_MISSION_ACTION = re.compile(r"-(pick|drop)-(\d+)$")
_NODE = re.compile(r"^zone-(\d+)-(\d+)$")
_DIGITS = "0123456789abcdefghijklmnopqrstuvwxyz"


def run_stamp(wall: float) -> str:
    """The stamp of a master's run started at ``wall`` (seconds since the epoch): its
    milliseconds in base 36, 8 characters until the year 2059."""
    n, out = int(wall * 1000), ""
    while n:
        n, k = divmod(n, 36)
        out = _DIGITS[k] + out
    return out or "0"


def new_order_id(agv: str, run: str, count: int) -> str:
    """The id of AGV ``agv``'s ``count``-th order of the master's run ``run``."""
    return f"{agv}-{run}-{count}"


def action_id(order: str, index: int, kind: str, mission: int | None) -> str:
    """The id of a node action: its order, step and kind, and for ``pick`` and ``drop``
    the mission (so that a restarted master reads from a vehicle's state which missions it
    picked and dropped)."""
    base = f"{order}-{index}-{kind}"
    return base if mission is None else f"{base}-{mission}"


def mission_action(action: str) -> tuple[str, int] | None:
    """``(kind, mission)`` of a ``pick`` or ``drop`` action id (None: another action's)."""
    match = _MISSION_ACTION.search(action)
    return None if match is None else (match.group(1), int(match.group(2)))


@dataclass(frozen=True)
class Settled:
    """What becomes of the missions of one vehicle (see the module docstring)."""

    delivered: tuple[int, ...] = ()
    """Missions its state shows dropped: delivered (recorded now, once)."""
    carried: int | None = None
    """The mission whose load it carries (picked up, not dropped): it stays with it."""
    again: tuple[int, ...] = ()
    """Missions it had and never picked up: given again."""


@dataclass
class Takeover:
    """What a master started on a history takes over (see the module docstring).

    Args:
        runs: the stamps of the master's earlier runs on this history.
        carried: each AGV's missions given and not delivered when the history ends.
        finished: the missions delivered by then: by whom, when.
        held: the zones each AGV held then (where it stood, and the zones ahead released
            to it), to keep closed to the others until it is heard.
        last: each AGV's last state in the history.
        paused: the AGVs an operator had paused (they stay paused).
    """

    runs: frozenset[str]
    carried: dict[str, list[int]]
    finished: dict[int, tuple[str, float]] = field(default_factory=dict)
    held: dict[str, list[Zone]] = field(default_factory=dict)
    last: dict[str, StateReported] = field(default_factory=dict)
    paused: set[str] = field(default_factory=set)
    pending: set[str] = field(default_factory=set)
    """The AGVs not heard yet since the restart (their missions wait for them)."""
    delivered: set[int] = field(init=False, default_factory=set)
    """The missions delivered: by then, and since, as settled."""

    def __post_init__(self) -> None:
        self.pending |= set(self.last) | set(self.carried)
        self.delivered = set(self.finished)

    def previous(self, agv: str, order: str) -> bool:
        """Whether ``order`` is one of an earlier run's orders to AGV ``agv``."""
        head, _, count = order.rpartition("-")
        prefix = f"{agv}-"
        return count.isdigit() and head.startswith(prefix) and head[len(prefix) :] in self.runs

    def waiting(self) -> set[int]:
        """The missions that wait for their AGV's first state."""
        return {m for name in self.pending for m in self.carried.get(name, [])}

    def given(self) -> set[int]:
        """The missions given when the history ends and not delivered."""
        return {m for missions in self.carried.values() for m in missions}

    def settle(self, agv: str, s: State) -> Settled | None:
        """The first states of AGV ``agv`` after the restart: None while it still runs the
        base of an earlier run's order (or an action), else what becomes of its missions (it
        is then settled: the next call returns an empty :class:`Settled`)."""
        if agv not in self.pending:
            return Settled()
        ours = self.previous(agv, s.order_id)
        if ours and (any(n.released for n in s.node_states)
                     or any(a.action_status in GOING_ON for a in s.action_states)):  # fmt: skip
            return None
        done: dict[tuple[str, int], str] = {}
        if ours:
            for a in s.action_states:
                kind = mission_action(a.action_id)
                if kind is not None:
                    done[kind] = a.action_status
        delivered: list[int] = []
        carried: int | None = None
        again: list[int] = []
        given = set(self.carried.get(agv, []))
        named = {m for _, m in done if m not in self.delivered}  # given after the last record
        for m in sorted(given | named):
            picked = done.get(("pick", m)) == "FINISHED"
            if done.get(("drop", m)) == "FINISHED":
                delivered.append(m)
            elif picked and carried is None:
                carried = m
            elif m in given:  # a mission it never picked up (or a second load: none is)
                if picked:
                    log.error("%s reports two loads picked up (missions %d and %d): %d is "
                              "given again", agv, carried, m, m)  # fmt: skip
                again.append(m)
        self.pending.discard(agv)
        self.delivered |= set(delivered)
        return Settled(tuple(delivered), carried, tuple(again))

    def zones_of(self, s: State) -> list[Zone]:
        """The zones of the nodes released to a vehicle, from its state."""
        out = []
        for n in s.node_states:
            match = _NODE.match(n.node_id)
            if n.released and match is not None:
                out.append((int(match.group(1)), int(match.group(2))))
        return out


def takeover(events: Iterable[Event], runs: Collection[str]) -> Takeover:
    """What a master started on a history of ``events`` takes over from the runs ``runs``
    before it: the missions delivered, those given and not delivered, and the zones each AGV
    held (the one it was last seen in, and the zones ahead its last state had released)."""
    finished: dict[int, tuple[str, float]] = {}
    given: dict[int, str] = {}
    last: dict[str, StateReported] = {}
    path: dict[str, tuple[Zone, ...]] = {}
    paused: set[str] = set()
    for e in events:
        if isinstance(e, MissionAssigned):
            given[e.mission] = e.agv
        elif isinstance(e, MissionFinished):
            finished[e.mission] = (e.agv, e.t)
            given.pop(e.mission, None)
        elif isinstance(e, PauseChanged):
            (paused.add if e.paused else paused.discard)(e.agv)
        elif isinstance(e, MissionWithdrawn) and given.get(e.mission) == e.agv:
            del given[e.mission]
        elif isinstance(e, StateReported):
            last[e.agv] = e
        elif isinstance(e, PathPlanned):
            path[e.agv] = e.path
    carried: dict[str, list[int]] = {}
    for m, agv in sorted(given.items()):
        carried.setdefault(agv, []).append(m)
    held = {name: _held(s, path.get(name, ())) for name, s in last.items() if s.zone is not None}
    return Takeover(frozenset(runs), carried, finished, held, last, paused)


def _held(s: StateReported, path: tuple[Zone, ...]) -> list[Zone]:
    assert s.zone is not None
    out = [tuple(s.zone)]
    if path and tuple(path[0]) == tuple(s.zone):
        out += [tuple(z) for z in path[1 : 1 + s.released]]  # visits count too: no fewer
    return [(int(a), int(b)) for a, b in dict.fromkeys(out)]
