"""The simulated fleet and floor, and the whole stack run together in one process.

:mod:`~agvtwin.sim.engine` wires the second control layer (:mod:`agvtwin.control`) to the
simulated vehicles (:mod:`~agvtwin.sim.first_layer`: their first layer and physics) and the
true floor (:mod:`~agvtwin.sim.world`), and runs them tick by tick;
:mod:`~agvtwin.sim.scenario` reads the scenario files it runs on; :mod:`~agvtwin.sim.missions`
makes the missions; :mod:`~agvtwin.sim.report` turns a run into figures.
"""
