"""Connections between the twin and vehicles: implementations of
:class:`~agvtwin.twin.vehicles.VehicleAdapter`.

:mod:`~agvtwin.adapters.sim` runs the in-process simulator behind it.
"""
