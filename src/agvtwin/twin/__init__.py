"""The digital twin: the live model of floor and fleet, changed only through events.

:mod:`~agvtwin.twin.events` holds the events, :mod:`~agvtwin.twin.model` the snapshot and
the pure reducer :func:`~agvtwin.twin.model.apply` (history, services and regeneration of the
graph from new maps build on them).
"""
