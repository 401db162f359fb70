"""The simulation model: planner, maneuvers and AGV physics together in one process.

:mod:`~agvtwin.sim.engine` runs the stack tick by tick; :mod:`~agvtwin.sim.scenario` reads
the scenario files it runs on; :mod:`~agvtwin.sim.missions` makes the missions;
:mod:`~agvtwin.sim.traffic` holds the zone-level traffic rules; :mod:`~agvtwin.sim.report`
turns a run into figures.
"""
