"""The border state machine of the first control layer (the paper's Fig. 6).

An AGV inside a zone is in one of five states: at one of the zone's four borders (the one it
entered through) or at the zone's centre (where it starts, stops, waits and charges). The
second control layer says which zone comes next; from (state, next zone) the machine picks the
maneuver and the state it leads to:

- from a border, to the zone across: **straight**; to a zone on the left or right: a
  **90-degree turn** (a quarter circle between the two border midpoints);
- from a border, staying in the zone: **stop** at the centre;
- from the centre, to a neighbour: **start** towards it, after a **spin** on the spot when
  the AGV does not face it yet (only for AGV types that can turn on the spot);
- from the centre, staying: **wait**.

Going back out through the border an AGV came in by is not one maneuver: it stops, spins
round and starts again. :func:`maneuver_table` lists every transition the machine allows,
generated from :func:`transition` itself.

Directions are the planners' headings: 0 E, 1 S, 2 W, 3 N (east = increasing zone column,
south = increasing zone row). A border is named by the side of the zone it lies on.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from agvtwin.errors import ParameterError

DIRECTIONS = "ESWN"


class Place(IntEnum):
    """Where in its zone an AGV is: on a border (by its side) or at the centre."""

    E = 0
    S = 1
    W = 2
    N = 3
    CENTRE = 4


class Kind(IntEnum):
    """The maneuver patterns of the first control layer."""

    STRAIGHT = 0
    LEFT = 1
    RIGHT = 2
    START = 3
    STOP = 4
    WAIT = 5
    SPIN = 6


STAY = -1
"""The ``next`` direction that means: the next zone is this zone."""


@dataclass(frozen=True)
class Maneuver:
    """One maneuver inside one zone.

    Attributes:
        kind: its pattern.
        heading: the AGV's heading (0 E .. 3 N) when it begins.
        exit: the direction it leaves the zone in (:data:`STAY` for stop, wait and spin); for a
            spin, the heading it turns to is ``turn_to``.
        turn_to: the heading after a spin (else the heading it ends with).
    """

    kind: Kind
    heading: int
    exit: int
    turn_to: int

    @property
    def end_heading(self) -> int:
        """The AGV's heading when the maneuver ends."""
        return self.turn_to


def opposite(direction: int) -> int:
    """The direction pointing the other way."""
    return (direction + 2) % 4


def transition(
    place: Place, heading: int, next_direction: int, can_spin: bool = True
) -> tuple[list[Maneuver], Place]:
    """The maneuvers that take an AGV at ``place`` facing ``heading`` towards the neighbour
    in ``next_direction`` (or :data:`STAY`), and the place they lead to (in the next zone).

    Raises:
        ParameterError: when the AGV would have to turn on the spot but cannot.
    """
    if place == Place.CENTRE:
        if next_direction == STAY:
            return [Maneuver(Kind.WAIT, heading, STAY, heading)], Place.CENTRE
        moves: list[Maneuver] = []
        if heading != next_direction:
            if not can_spin:
                raise ParameterError(
                    f"an AGV facing {DIRECTIONS[heading]} at a zone centre must turn on the spot "
                    f"to leave {DIRECTIONS[next_direction]}, and this AGV type cannot"
                )
            moves.append(Maneuver(Kind.SPIN, heading, STAY, next_direction))
        moves.append(Maneuver(Kind.START, next_direction, next_direction, next_direction))
        return moves, Place(opposite(next_direction))
    if heading != opposite(int(place)):
        raise ValueError(f"an AGV on border {place.name} faces {DIRECTIONS[opposite(place)]}")
    if next_direction == STAY:
        return [Maneuver(Kind.STOP, heading, STAY, heading)], Place.CENTRE
    if next_direction == int(place):  # back out the way it came: stop, spin round, start
        stop, _ = transition(place, heading, STAY)
        out, where = transition(Place.CENTRE, heading, next_direction, can_spin)
        return stop + out, where
    if next_direction == heading:
        kind = Kind.STRAIGHT
    elif next_direction == (heading + 1) % 4:
        kind = Kind.RIGHT  # clockwise: E -> S
    else:
        kind = Kind.LEFT
    return [Maneuver(kind, heading, next_direction, next_direction)], Place(
        opposite(next_direction)
    )


def maneuver_table(can_spin: bool = True) -> list[tuple[str, str, list[str], str]]:
    """Every transition of the machine as ``(from, next, maneuvers, to)``, e.g.
    ``("S", "W", ["LEFT"], "E")``: entered by the south border, next zone west, a left
    turn, then in the next zone at its east border (the paper's list of all maneuvers)."""
    rows = []
    for place in Place:
        headings = range(4) if place == Place.CENTRE else [opposite(int(place))]
        for heading in headings:
            for nxt in [*range(4), STAY]:
                try:
                    moves, where = transition(place, heading, nxt, can_spin)
                except ParameterError:
                    continue
                start = place.name if place != Place.CENTRE else f"CENTRE-{DIRECTIONS[heading]}"
                target = "stay" if nxt == STAY else DIRECTIONS[nxt]
                rows.append((start, target, [m.kind.name for m in moves], where.name))
    return rows
