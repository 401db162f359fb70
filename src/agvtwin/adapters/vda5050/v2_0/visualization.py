"""``visualization`` in 2.0: as in 2.1."""

from agvtwin.adapters.vda5050.v2_1.visualization import AgvPosition, Velocity, Visualization

__all__ = ["AgvPosition", "Velocity", "Visualization"]
