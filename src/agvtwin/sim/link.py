"""The network between the twin and its vehicles, cut where the scenario puts the control layers.

The paper's twin is hybrid: each control layer runs inside the twin or on the vehicles. The
second layer (missions, zone paths, zone reservations) plans for the whole fleet, so it runs
in the twin (VDA 5050's master control); the first layer (maneuvers, speed profiles, releasing
the zones left behind) runs on board with ``layers: [second]`` and in the twin with
``layers: [first, second]``. The physical layer is the vehicles'. Where the cut lies decides
what crosses the link:

=================  ======================================  =====================================
layers             twin to vehicle                         vehicle to twin
=================  ======================================  =====================================
``[second]``       ``order``: zones and station visits     ``left``: a zone its footprint has
                   appended to the AGV's route, or its     left
                   route cut; ``grant``: a zone it may
                   enter now
``[first,          ``trajectory``: the maneuvers up to     ``pose``: position, heading and speed
second]``          where it must stop, with their speed    every ``feedback`` seconds
                   limits, whenever they change
both               (the services' commands reach the       ``state``: each AGV's state report
                   second layer inside the twin)           (see :mod:`agvtwin.adapters.sim`)
=================  ======================================  =====================================

Every message takes ``latency`` seconds. The zone protocol keeps a slow link safe: a grant seen
late only makes the AGV wait, a release heard late only keeps a zone held longer. So the
simulation delays exactly those two: an AGV sees a grant ``latency`` after the twin gave it
(as an order, or inside a trajectory), and the twin releases a zone ``latency`` after the AGV
left it (``[second]``) or after the first pose report that shows it left, plus ``latency``
(``[first, second]``); zones an AGV kept while it braked for a cut route are let go the
same way. A cut route (a zone closed ahead) is applied at once in the simulation, but the twin
keeps every zone the AGV could reach while the cut travels (``latency`` times its speed more)
as a real AGV would drive on until it hears. Messages are counted with their payload's size as
compact JSON (no envelope: VDA 5050's header adds about 100 bytes to each), an ``order`` and
a ``grant`` for each zone (VDA 5050 sends one order update for both).
"""

from __future__ import annotations

import heapq
import json
import math
from collections import Counter
from dataclasses import dataclass

from agvtwin.errors import ParameterError

LAYERS = (("second",), ("first", "second"))
"""The control layers that may run in the twin (the second always does: it plans the fleet)."""
DOWN = ("order", "grant", "trajectory")
"""Kinds of message from the twin to a vehicle."""
UP = ("left", "pose", "state")
"""Kinds of message from a vehicle to the twin."""


@dataclass(frozen=True)
class LinkOptions:
    """Where the control layers run and how the link between twin and vehicles behaves.

    Attributes:
        layers: the control layers inside the twin, one of :data:`LAYERS`.
        latency: seconds each message takes, one way.
        feedback: seconds between pose reports, when the first layer runs in the twin.
    """

    layers: tuple[str, ...] = ("second",)
    latency: float = 0.0
    feedback: float = 0.1

    def __post_init__(self) -> None:
        layers = tuple(sorted(set(self.layers)))
        if layers not in LAYERS:
            raise ParameterError(
                f"layers {list(self.layers)} cannot run in the twin: choose [second] (the AGVs "
                "do their maneuvers on board) or [first, second] (the twin sends trajectories); "
                "the second layer always runs in the twin, it plans for the whole fleet"
            )
        object.__setattr__(self, "layers", layers)
        if not (self.latency >= 0 and math.isfinite(self.latency)):
            raise ParameterError(f"the link's latency must be >= 0 s, got {self.latency}")
        if not self.feedback > 0:
            raise ParameterError(f"the pose feedback period must be > 0 s, got {self.feedback}")

    @property
    def first_in_twin(self) -> bool:
        """Whether the twin runs the first layer too (and sends trajectories)."""
        return "first" in self.layers


_COMPACT = json.JSONEncoder(separators=(",", ":"))  # made once: json.dumps makes one per call


def size_of(payload: object) -> int:
    """Bytes of a message as compact JSON."""
    return len(_COMPACT.encode(payload))


class Link:
    """The simulated link: message counts and the grants and releases on their way.

    Args:
        options: where the layers run, latency and feedback.
        start: the clock at the start (pose reports are due from then on).
    """

    def __init__(self, options: LinkOptions, start: float = 0.0) -> None:
        self.options = options
        self.start = start
        self.messages: Counter[str] = Counter()
        self.bytes: Counter[str] = Counter()
        self.next_feedback = start
        self.in_flight: Counter[tuple[int, int]] = Counter()
        """(AGV, zone) whose release is on its way to the twin (how many): not the AGV's to
        enter."""
        self._releases: list[tuple[float, int, int, int]] = []
        self._grants: list[tuple[float, int, int]] = []
        self._seq = 0

    def send(self, kind: str, payload: object) -> None:
        """Count one message of ``kind`` (one of :data:`DOWN` or :data:`UP`)."""
        assert kind in DOWN or kind in UP, kind
        self.messages[kind] += 1
        self.bytes[kind] += size_of(payload)

    def crosses(self, kind: str) -> bool:
        """Whether messages of ``kind`` cross the link with these layers (else they stay
        inside the twin or inside the vehicle)."""
        if kind in ("order", "grant", "left"):
            return not self.options.first_in_twin
        if kind in ("trajectory", "pose"):
            return self.options.first_in_twin
        return True

    def released(self, t: float, agv: int, zone: int) -> bool:
        """AGV ``agv`` left ``zone`` at ``t``: True if the twin knows at once, else the
        release is on its way (:meth:`arrived` gives it when it is due)."""
        o = self.options
        at = t
        if o.first_in_twin:  # the twin sees it in the next pose report
            k = math.ceil((t - self.start) / o.feedback - 1e-6)
            at = self.start + k * o.feedback
        at += o.latency
        if at <= t + 1e-9:
            return True
        self._seq += 1
        heapq.heappush(self._releases, (at, self._seq, agv, zone))
        self.in_flight[(agv, zone)] += 1
        return False

    def arrived(self, t: float) -> list[tuple[int, int]]:
        """The releases (AGV, zone) that reach the twin by ``t``, in the order sent."""
        out = []
        while self._releases and self._releases[0][0] <= t + 1e-9:
            _, _, agv, zone = heapq.heappop(self._releases)
            self.in_flight[(agv, zone)] -= 1
            if self.in_flight[(agv, zone)] <= 0:
                del self.in_flight[(agv, zone)]
            out.append((agv, zone))
        return out

    def granted(self, t: float, agv: int) -> None:
        """The twin gave AGV ``agv`` a zone at ``t``: it sees it ``latency`` later."""
        if self.options.latency > 0:
            self._seq += 1
            heapq.heappush(self._grants, (t + self.options.latency, self._seq, agv))

    def seen(self, t: float) -> list[int]:
        """The AGVs that see a grant by ``t`` (to look at their way again)."""
        out = []
        while self._grants and self._grants[0][0] <= t + 1e-9:
            out.append(heapq.heappop(self._grants)[2])
        return out

    def feedback_due(self, t: float) -> bool:
        """Whether the vehicles send their poses now (first layer in the twin); moves the
        next report on."""
        if not self.options.first_in_twin or t + 1e-9 < self.next_feedback:
            return False
        while self.next_feedback <= t + 1e-9:
            self.next_feedback += self.options.feedback
        return True

    def traffic(self, seconds: float, agvs: int) -> dict[str, object]:
        """What crossed the link: messages and bytes per kind and per direction, and the
        rate per AGV."""
        down = sum(self.messages[k] for k in DOWN)
        up = sum(self.messages[k] for k in UP)
        down_b = sum(self.bytes[k] for k in DOWN)
        up_b = sum(self.bytes[k] for k in UP)
        per = max(seconds, 1e-12) * max(agvs, 1)
        return {
            "layers_in_twin": list(self.options.layers),
            "latency_seconds": self.options.latency,
            "feedback_seconds": self.options.feedback if self.options.first_in_twin else None,
            "messages": {k: self.messages[k] for k in DOWN + UP if self.messages[k]},
            "bytes": {k: self.bytes[k] for k in DOWN + UP if self.bytes[k]},
            "messages_down": down,
            "messages_up": up,
            "bytes_down": down_b,
            "bytes_up": up_b,
            "messages_per_agv_second": (down + up) / per,
            "bytes_per_agv_second": (down_b + up_b) / per,
        }
