"""The second control layer at run time, inside the twin (the paper's Fig. 1): missions to
AGVs, calls of the planner, zone reservations, closures, traffic rules, parking and charging
errands, behind one interface that simulated and real vehicles share.

:class:`~agvtwin.control.runtime.Control` is the runtime: reports in (zones left, visits done,
missions and closures asked for), routes, grants and cuts out, and what it asks of the layer
below in :class:`~agvtwin.control.words.Vehicles`. The simulated fleet
(:class:`agvtwin.sim.first_layer.FirstLayer`) and the vehicles of a VDA 5050 fleet
(:class:`~agvtwin.control.master.MasterControl`) are the two kinds of layer below.
"""
