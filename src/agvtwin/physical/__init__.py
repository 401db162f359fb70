"""The physical layer: AGV kinematics and battery, on-board tracking control, safety stop.

:func:`~agvtwin.physical.model.step` is the pure transition of the whole fleet;
:func:`~agvtwin.physical.control.track` follows the first layer's reference;
:func:`~agvtwin.physical.safety.safety_stops` brakes AGVs that come too close to another.
"""

from agvtwin.physical.control import Reference, track
from agvtwin.physical.model import AgvParams, Command, FleetState, fleet, step
from agvtwin.physical.safety import contacts, safety_stops

__all__ = [
    "AgvParams",
    "Command",
    "FleetState",
    "Reference",
    "contacts",
    "fleet",
    "safety_stops",
    "step",
    "track",
]
