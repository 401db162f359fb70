"""The first control layer: zone transitions as maneuvers (paper, section IV.D, Fig. 5-6).

:mod:`~agvtwin.maneuver.machine` is the border state machine that picks a maneuver from the
current and the next zone; :mod:`~agvtwin.maneuver.trajectory` gives each maneuver its
continuous reference trajectory and speed profile.
"""

from agvtwin.maneuver.machine import STAY, Kind, Maneuver, Place, maneuver_table, transition
from agvtwin.maneuver.trajectory import Primitive, primitive, reference, speed_profile

__all__ = [
    "STAY",
    "Kind",
    "Maneuver",
    "Place",
    "Primitive",
    "maneuver_table",
    "primitive",
    "reference",
    "speed_profile",
    "transition",
]
