"""VDA 5050: the interface between a master control and AGVs of any make (JSON over MQTT).

``v2_1`` and ``v2_0`` hold the messages of each version as pydantic models, one module per
message (``order``, ``instant_actions``, ``state``, ``connection``, ``factsheet``,
``visualization``); 2.0's modules take 2.1's models where the versions agree and define
their own where they differ. ``common`` holds what every message shares: the header, the
field naming (camelCase on the wire) and the timestamp format. The tests check what the
models write against the official JSON schemas in ``../shared/vda5050``.
"""
