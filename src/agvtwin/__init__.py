"""agvtwin: a digital-twin-assisted fleet controller for AGVs.

The package mirrors the three control layers of Azangoo et al. (2021): ``floor`` turns a map
image into the zone graph of eq. (1); later packages plan on it, maneuver and drive vehicles.
"""

__version__ = "0.1.0"
