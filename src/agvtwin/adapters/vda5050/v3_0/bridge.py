"""VDA 5050 3.0 messages to and from the 2.1 ones the master and the simulated vehicle work in.

The master reads a 3.0 vehicle's ``state``, ``connection``, ``factsheet`` and
``visualization`` as 2.1 (``*_in``) and writes its ``order`` and ``instantActions`` as 3.0
(``*_out``); the simulated vehicle (``agv-sim --version 3.0``) does the opposite
(``vehicle_*``). What 3.0 adds that 2.1 cannot say (zone sets, zone requests, responses) is
handled apart (:mod:`agvtwin.adapters.vda5050.zones`); what 2.1 has no word for is mapped to
the nearest that means the same to a master, as each function says.

The conversion works on the wire form (camelCase JSON), field by field, and the result is read
by the target version's model, so that what comes out is checked as strictly as what came in.
"""

from __future__ import annotations

import json
from typing import Any

from agvtwin.adapters.vda5050.v2_1 import VERSION as VERSION_2_1
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.factsheet import Factsheet
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Order
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.adapters.vda5050.v2_1.visualization import Visualization
from agvtwin.adapters.vda5050.v3_0 import VERSION
from agvtwin.adapters.vda5050.v3_0 import connection as v3_connection
from agvtwin.adapters.vda5050.v3_0 import factsheet as v3_factsheet
from agvtwin.adapters.vda5050.v3_0 import instant_actions as v3_instant_actions
from agvtwin.adapters.vda5050.v3_0 import order as v3_order
from agvtwin.adapters.vda5050.v3_0 import state as v3_state
from agvtwin.adapters.vda5050.v3_0 import visualization as v3_visualization
from agvtwin.adapters.vda5050.v3_0.state import ZoneRequest, ZoneSetState

Wire = dict[str, Any]

_CONNECTION_IN = {"CONNECTION_BROKEN": "CONNECTIONBROKEN", "HIBERNATING": "OFFLINE"}
"""3.0 connection states in 2.1: a hibernating robot sends no states and takes no orders
until woken, so the master plans round it as round one that is off line."""
_ACTION_STATUS_IN = {"PAUSED": "RUNNING", "RETRIABLE": "FAILED"}
"""3.0 action statuses in 2.1: a paused action is not done; a retriable one has failed (the
master does not retry actions: it plans anew, as for a failed one)."""
_ERROR_LEVEL_IN = {"URGENT": "WARNING", "CRITICAL": "FATAL"}
"""3.0 error levels in 2.1: URGENT goes on driving (a warning to the master); CRITICAL stands
still until a new order (a fault to the master, as 2.1's FATAL)."""
_MODE_IN = {"STARTUP": "SERVICE", "INTERVENED": "MANUAL", "TEACH_IN": "TEACHIN"}
"""3.0 operating modes in 2.1: starting up, the robot takes no orders yet (as in SERVICE);
INTERVENED, someone drives it by hand (MANUAL)."""
_KINEMATICS_IN = {"DIFFERENTIAL": "DIFF", "OMNIDIRECTIONAL": "OMNI", "THREE_WHEEL": "THREEWHEEL"}
_NAVIGATION_IN = {"FREELY_NAVIGATING": "AUTONOMOUS"}
_NUMBER = {"FLOAT": "NUMBER"}
"""2.1's FLOAT parameter type in 3.0 (which has NUMBER and INTEGER)."""
_LOCALIZATION_2_1 = ("NATURAL", "REFLECTOR", "RFID", "DMC", "SPOT", "GRID")
_CLASSES_2_1 = ("FORKLIFT", "CONVEYOR", "TUGGER", "CARRIER")


def _json(wire: Wire) -> str:
    return json.dumps(wire, separators=(",", ":"))


def _renamed(wire: Wire, names: dict[str, str]) -> Wire:
    """``wire`` with its keys ``names`` renamed (the others kept)."""
    return {names.get(k, k): v for k, v in wire.items()}


# the master reads a 3.0 robot ------------------------------------------------------------------


def state_in(s: v3_state.State) -> State:
    """A 3.0 state as 2.1: ``mobileRobotPosition`` is ``agvPosition`` (``localized`` its
    ``positionInitialized``), ``powerSupply`` the battery, the instant actions' states join the
    order's (where 2.1 reports them); zone requests and zone sets are read apart."""
    w = s.wire()
    out: Wire = {k: w[k] for k in ("headerId", "timestamp", "version", "manufacturer",
                                   "serialNumber", "orderId", "orderUpdateId", "lastNodeId",
                                   "lastNodeSequenceId", "driving", "nodeStates", "edgeStates")
                 if k in w}  # fmt: skip
    for key in ("paused", "newBaseRequest", "distanceSinceLastNode", "velocity", "loads",
                "information", "maps"):  # fmt: skip
        if key in w:
            out[key] = w[key]
    out["nodeStates"] = [_renamed(n, {"nodeDescriptor": "nodeDescription"})
                         for n in w["nodeStates"]]  # fmt: skip
    out["edgeStates"] = [  # without trajectories: the master reads none, and 3.0's may leave
        {k: v for k, v in _renamed(e, {"edgeDescriptor": "edgeDescription"}).items()
         if k != "trajectory"}  # out the degree and knots 2.1 requires
        for e in w["edgeStates"]
    ]  # fmt: skip
    out["maps"] = [_renamed(m, {"mapDescriptor": "mapDescription"}) for m in w.get("maps", [])]
    out["information"] = [_renamed(i, {"infoDescriptor": "infoDescription"})
                          for i in w.get("information", [])]  # fmt: skip
    out["operatingMode"] = _MODE_IN.get(w["operatingMode"], w["operatingMode"])
    pos = w.get("mobileRobotPosition")
    if pos is not None:
        out["agvPosition"] = {**_renamed(pos, {"localized": "positionInitialized"})}
    out["actionStates"] = [
        {**_renamed(a, {"actionDescriptor": "actionDescription",
                        "actionResult": "resultDescription"}),
         "actionStatus": _ACTION_STATUS_IN.get(a["actionStatus"], a["actionStatus"])}
        for a in [*w["actionStates"], *w["instantActionStates"]]
    ]  # fmt: skip
    power = w["powerSupply"]
    out["batteryState"] = {"batteryCharge": power["stateOfCharge"], "charging": power["charging"],
                           **{k2: power[k3] for k3, k2 in (("batteryVoltage", "batteryVoltage"),
                                                          ("batteryHealth", "batteryHealth"),
                                                          ("range", "reach"))
                              if k3 in power}}  # fmt: skip
    out["errors"] = [
        {k: v for k, v in e.items() if not k.endswith("Translations")}
        | {"errorLevel": _ERROR_LEVEL_IN.get(e["errorLevel"], e["errorLevel"])}
        for e in w["errors"]
    ]
    safety = w["safetyState"]
    out["safetyState"] = {"eStop": safety["activeEmergencyStop"],
                          "fieldViolation": safety["fieldViolation"]}  # fmt: skip
    return State.decode(_json(out))


def connection_in(c: v3_connection.Connection) -> Connection:
    """A 3.0 connection as 2.1 (CONNECTION_BROKEN; HIBERNATING as OFFLINE: see above)."""
    w = c.wire()
    w["connectionState"] = _CONNECTION_IN.get(w["connectionState"], w["connectionState"])
    return Connection.decode(_json(w))


def visualization_in(v: v3_visualization.Visualization) -> Visualization:
    """A 3.0 visualization as 2.1 (the position and velocity; the paths are not read)."""
    w = v.wire()
    keys = ("headerId", "timestamp", "version", "manufacturer", "serialNumber", "velocity")
    out: Wire = {k: w[k] for k in keys if k in w}
    if "mobileRobotPosition" in w:
        out["agvPosition"] = _renamed(w["mobileRobotPosition"],
                                      {"localized": "positionInitialized"})  # fmt: skip
    return Visualization.decode(_json(out))


def factsheet_in(f: v3_factsheet.Factsheet) -> Factsheet:
    """A 3.0 factsheet as 2.1: what the master reads of it (speeds, the protocol's limits and
    timing, the actions and their parameters) field for field; the type, whose 3.0 names are
    open-ended, as the nearest 2.1 names (a kinematics or class 2.1 has not: DIFF, CARRIER)."""
    w = f.wire()
    t = w["typeSpecification"]
    kinematic = _KINEMATICS_IN.get(t["mobileRobotKinematics"], "DIFF")
    named = {_NAVIGATION_IN.get(n, n) for n in t["navigationTypes"]}
    navigation = sorted(named & {"PHYSICAL_LINE_GUIDED", "VIRTUAL_LINE_GUIDED", "AUTONOMOUS"})
    p = w["physicalParameters"]
    limits = w["protocolLimits"]
    strings = limits["maximumStringLengths"]
    arrays = limits["maximumArrayLengths"]
    timing = limits["timing"]
    out: Wire = {
        **{k: w[k] for k in ("headerId", "timestamp", "version", "manufacturer", "serialNumber")},
        "typeSpecification": {
            "seriesName": t["seriesName"],
            "agvKinematic": kinematic,
            "agvClass": t["mobileRobotClass"] if t["mobileRobotClass"] in _CLASSES_2_1
            else "CARRIER",
            "maxLoadMass": t["maximumLoadMass"],
            "localizationTypes": [x for x in t["localizationTypes"] if x in _LOCALIZATION_2_1],
            "navigationTypes": navigation or ["AUTONOMOUS"],
        },
        "physicalParameters": {
            "speedMin": p["minimumSpeed"], "speedMax": p["maximumSpeed"],
            "accelerationMax": p["maximumAcceleration"],
            "decelerationMax": p["maximumDeceleration"], "heightMin": p["minimumHeight"],
            "heightMax": p["maximumHeight"], "width": p["width"], "length": p["length"],
        },
        "protocolLimits": {
            "maxStringLens": {k2: strings[k3] for k3, k2 in (
                ("maximumMessageLength", "msgLen"), ("maximumTopicSerialLength", "topicSerialLen"),
                ("maximumTopicElementLength", "topicElemLen"), ("maximumIdLength", "idLen"),
                ("idNumericalOnly", "idNumericalOnly"), ("maximumLoadIdLength", "loadIdLen"))
                if strings.get(k3) is not None},
            "maxArrayLens": {k: v for k, v in arrays.items()
                             if v and k in _ARRAY_LIMITS_2_1},
            "timing": {"minOrderInterval": timing["minimumOrderInterval"],
                       "minStateInterval": timing["minimumStateInterval"],
                       **{k: timing[k] for k in ("defaultStateInterval", "visualizationInterval")
                          if k in timing}},
        },
        "protocolFeatures": {
            "optionalParameters": [
                {k: o[k] for k in ("parameter", "support")}
                for o in w["protocolFeatures"]["optionalParameters"]
            ],
            "agvActions": [
                {"actionType": a["actionType"],
                 "actionScopes": [s for s in a["actionScopes"] if s != "ZONE"],
                 **({"actionDescription": a["actionDescription"]}
                    if "actionDescription" in a else {}),
                 **({"actionParameters": [
                     {k: x[k] for k in ("key", "valueDataType", "isOptional") if k in x}
                     for x in a["actionParameters"]]} if "actionParameters" in a else {})}
                for a in w["protocolFeatures"]["mobileRobotActions"]
            ],
        },
        "agvGeometry": {"envelopes2d": [
            {"set": e["envelope2dId"], "polygonPoints": e["vertices"]}
            for e in w["mobileRobotGeometry"].get("envelopes2d", [])]},
        "loadSpecification": {},
    }  # fmt: skip
    return Factsheet.decode(_json(out))


_ARRAY_LIMITS_2_1 = (
    "order.nodes", "order.edges", "node.actions", "edge.actions", "actions.actionsParameters",
    "instantActions", "trajectory.knotVector", "trajectory.controlPoints", "state.nodeStates",
    "state.edgeStates", "state.loads", "state.actionStates", "state.errors", "state.information",
    "error.errorReferences", "information.infoReferences",
)  # fmt: skip


def supported_zones(f: v3_factsheet.Factsheet) -> list[str]:
    """The zone types a 3.0 robot says it understands."""
    return list(f.type_specification.supported_zones or [])


def zone_limit(f: v3_factsheet.Factsheet) -> int | None:
    """The most zones a zone set for this robot may hold (None: no limit given)."""
    return f.protocol_limits.maximum_array_lengths.zone_set_zones or None


def instant_limit(f: v3_factsheet.Factsheet) -> int | None:
    """The most instant action states a robot's state holds (None: no limit given)."""
    return f.protocol_limits.maximum_array_lengths.state_instant_action_states or None


def order_out(o: Order) -> v3_order.Order:
    """A 2.1 order as 3.0: the edges lose their start and end nodes (3.0 finds them by
    sequence id), ``maxSpeed`` is ``maximumSpeed``, a node's ``allowedDeviationXY`` radius is a
    circle (an ellipse with equal axes), every node and edge lists its actions."""
    w = o.wire()
    out = {k: w[k] for k in ("headerId", "timestamp", "manufacturer", "serialNumber", "orderId",
                             "orderUpdateId")}  # fmt: skip
    out["version"] = VERSION
    nodes = []
    for n in w["nodes"]:
        node = {**_renamed(n, {"nodeDescription": "nodeDescriptor"}),
                "actions": [_action_out(a) for a in n.get("actions", [])]}  # fmt: skip
        pos = node.get("nodePosition")
        if pos is not None:
            pos = {k: v for k, v in pos.items() if k != "mapDescription"}
            if "allowedDeviationXY" in pos:
                r = pos["allowedDeviationXY"]
                pos["allowedDeviationXY"] = {"a": r, "b": r, "theta": 0.0}
            node["nodePosition"] = pos
        nodes.append(node)
    edges = []
    for e in w["edges"]:
        edge = {k: v for k, v in e.items() if k not in ("startNodeId", "endNodeId",
                                                         "rotationAllowed")}  # fmt: skip
        edge = _renamed(edge, {"edgeDescription": "edgeDescriptor", "maxSpeed": "maximumSpeed",
                               "maxHeight": "maximumMobileRobotHeight",
                               "minHeight": "minimumLoadHandlingDeviceHeight"})  # fmt: skip
        edge["actions"] = [_action_out(a) for a in e.get("actions", [])]
        edges.append(edge)
    out["nodes"], out["edges"] = nodes, edges
    return v3_order.Order.decode(_json(out))


def _action_out(a: Wire) -> Wire:
    return _renamed(a, {"actionDescription": "actionDescriptor"})


def instant_actions_out(m: InstantActions) -> v3_instant_actions.InstantActions:
    """2.1 instant actions as 3.0 (their blocking type is always NONE in 3.0)."""
    w = m.wire()
    w["version"] = VERSION
    w["actions"] = [{**_action_out(a), "blockingType": "NONE"} for a in w["actions"]]
    return v3_instant_actions.InstantActions.decode(_json(w))


# the simulated robot speaks 3.0 ----------------------------------------------------------------


def vehicle_order_in(o: v3_order.Order) -> Order:
    """A 3.0 order as the simulated vehicle reads it (2.1): each edge joins the nodes before
    and after it in sequence, an ellipse of deviation is its smaller axis."""
    w = o.wire()
    by_sequence = {n["sequenceId"]: n["nodeId"] for n in w["nodes"]}
    out = {k: w[k] for k in ("headerId", "timestamp", "manufacturer", "serialNumber", "orderId",
                             "orderUpdateId")}  # fmt: skip
    out["version"] = VERSION_2_1
    nodes = []
    for n in w["nodes"]:
        node = _renamed(n, {"nodeDescriptor": "nodeDescription"})
        node["actions"] = [_action_in(a) for a in n["actions"]]
        pos = node.get("nodePosition")
        if pos is not None and "allowedDeviationXY" in pos:
            d = pos["allowedDeviationXY"]
            node["nodePosition"] = {**pos, "allowedDeviationXY": min(d["a"], d["b"])}
        nodes.append(node)
    edges = []
    for e in w["edges"]:
        q = e["sequenceId"]
        if q - 1 not in by_sequence or q + 1 not in by_sequence:
            raise ValueError(f"edge {e['edgeId']!r} (sequenceId {q}) joins no two nodes of the "
                             "order (3.0: the nodes of sequence ids n-1 and n+1)")  # fmt: skip
        edge = _renamed(e, {"edgeDescriptor": "edgeDescription", "maximumSpeed": "maxSpeed",
                            "maximumMobileRobotHeight": "maxHeight",
                            "minimumLoadHandlingDeviceHeight": "minHeight"})  # fmt: skip
        edge = {k: v for k, v in edge.items() if k not in ("reachOrientationBeforeEntering",
                                                           "corridor")}  # fmt: skip
        edge["startNodeId"], edge["endNodeId"] = by_sequence[q - 1], by_sequence[q + 1]
        edge["actions"] = [_action_in(a) for a in e["actions"]]
        edges.append(edge)
    out["nodes"], out["edges"] = nodes, edges
    return Order.decode(_json(out))


def _action_in(a: Wire) -> Wire:
    return {k: v for k, v in _renamed(a, {"actionDescriptor": "actionDescription"}).items()
            if k != "retriable"}  # fmt: skip


def vehicle_instant_actions_in(m: v3_instant_actions.InstantActions) -> InstantActions:
    """3.0 instant actions as the simulated vehicle reads them (2.1)."""
    w = m.wire()
    w["version"] = VERSION_2_1
    w["actions"] = [_action_in(a) for a in w["actions"]]
    return InstantActions.decode(_json(w))


def vehicle_state_out(
    s: State,
    zone_requests: list[ZoneRequest],
    zone_sets: list[ZoneSetState],
    instant_ids: set[str],
) -> v3_state.State:
    """The simulated vehicle's 2.1 state as 3.0: the actions of ``instant_ids`` reported as
    instant actions, with its zone requests and stored zone sets."""
    w = s.wire()
    out: Wire = {k: w[k] for k in ("headerId", "timestamp", "manufacturer", "serialNumber",
                                   "orderId", "orderUpdateId", "lastNodeId",
                                   "lastNodeSequenceId", "driving") if k in w}  # fmt: skip
    out["version"] = VERSION
    for key in ("paused", "newBaseRequest", "distanceSinceLastNode", "velocity", "loads"):
        if key in w:
            out[key] = w[key]
    out["nodeStates"] = [_renamed(n, {"nodeDescription": "nodeDescriptor"})
                         for n in w["nodeStates"]]  # fmt: skip
    out["edgeStates"] = [_renamed(e, {"edgeDescription": "edgeDescriptor"})
                         for e in w["edgeStates"]]  # fmt: skip
    out["operatingMode"] = {"TEACHIN": "TEACH_IN"}.get(w["operatingMode"], w["operatingMode"])
    if "agvPosition" in w:
        pos = {k: v for k, v in w["agvPosition"].items() if k != "mapDescription"}
        out["mobileRobotPosition"] = _renamed(pos, {"positionInitialized": "localized"})
    names = {"actionDescription": "actionDescriptor", "resultDescription": "actionResult"}
    states = [_renamed(a, names) for a in w["actionStates"]]
    out["actionStates"] = [a for a in states if a["actionId"] not in instant_ids]
    out["instantActionStates"] = [a for a in states if a["actionId"] in instant_ids]
    b = w["batteryState"]
    out["powerSupply"] = {"stateOfCharge": b["batteryCharge"], "charging": b["charging"]}
    out["errors"] = w["errors"]
    out["safetyState"] = {"activeEmergencyStop": {"AUTOACK": "NONE"}.get(
        w["safetyState"]["eStop"], w["safetyState"]["eStop"]),
        "fieldViolation": w["safetyState"]["fieldViolation"]}  # fmt: skip
    out["zoneRequests"] = [r.wire() for r in zone_requests]
    out["zoneSets"] = [z.wire() for z in zone_sets]
    return v3_state.State.decode(_json(out))


def vehicle_connection_out(c: Connection) -> v3_connection.Connection:
    """The simulated vehicle's connection message in 3.0."""
    w = c.wire()
    w["version"] = VERSION
    w["connectionState"] = {"CONNECTIONBROKEN": "CONNECTION_BROKEN"}.get(
        w["connectionState"], w["connectionState"]
    )
    return v3_connection.Connection.decode(_json(w))


def vehicle_visualization_out(
    v: Visualization, header: dict[str, object], state_header_id: int
) -> v3_visualization.Visualization:
    """The simulated vehicle's visualization in 3.0, with its header and the state it goes
    with (both required in 3.0)."""
    w = v.wire()
    out: Wire = {**header, "version": VERSION, "referenceStateHeaderId": state_header_id}
    if "velocity" in w:
        out["velocity"] = w["velocity"]
    if "agvPosition" in w:
        pos = {k: v for k, v in w["agvPosition"].items() if k != "mapDescription"}
        out["mobileRobotPosition"] = _renamed(pos, {"positionInitialized": "localized"})
    return v3_visualization.Visualization.decode(_json(out))


def vehicle_factsheet_out(
    f: Factsheet, zones: list[str], zone_limit: int | None = None
) -> v3_factsheet.Factsheet:
    """The simulated vehicle's factsheet in 3.0, saying it understands the zone types
    ``zones`` (at most ``zone_limit`` per set)."""
    w = f.wire()
    t, p = w["typeSpecification"], w["physicalParameters"]
    limits = w["protocolLimits"]
    strings = limits["maxStringLens"]
    arrays = dict(limits["maxArrayLens"])
    if zone_limit is not None:
        arrays["zoneSet.zones"] = zone_limit
    timing = limits["timing"]
    kinematics = {v: k for k, v in _KINEMATICS_IN.items()}
    envelopes = w.get("agvGeometry", {}).get("envelopes2d", [])
    out: Wire = {
        **{k: w[k] for k in ("headerId", "timestamp", "manufacturer", "serialNumber")},
        "version": VERSION,
        "typeSpecification": {
            "seriesName": t["seriesName"],
            "mobileRobotKinematics": kinematics[t["agvKinematic"]],
            "mobileRobotClass": t["agvClass"], "maximumLoadMass": t["maxLoadMass"],
            "localizationTypes": t["localizationTypes"],
            "navigationTypes": [{"AUTONOMOUS": "FREELY_NAVIGATING"}.get(n, n)
                                for n in t["navigationTypes"]],
            "supportedZones": zones,
        },
        "physicalParameters": {
            "minimumSpeed": p["speedMin"], "maximumSpeed": p["speedMax"],
            "maximumAcceleration": p["accelerationMax"],
            "maximumDeceleration": p["decelerationMax"],
            "minimumHeight": p.get("heightMin", 0.0), "maximumHeight": p["heightMax"],
            "width": p["width"], "length": p["length"],
        },
        "protocolLimits": {
            "maximumStringLengths": {k3: strings[k2] for k2, k3 in (
                ("msgLen", "maximumMessageLength"), ("idLen", "maximumIdLength"),
                ("topicSerialLen", "maximumTopicSerialLength"),
                ("topicElemLen", "maximumTopicElementLength"),
                ("idNumericalOnly", "idNumericalOnly"), ("loadIdLen", "maximumLoadIdLength"))
                if k2 in strings},
            "maximumArrayLengths": arrays,
            "timing": {"minimumOrderInterval": timing["minOrderInterval"],
                       "minimumStateInterval": timing["minStateInterval"],
                       **{k: timing[k] for k in ("defaultStateInterval", "visualizationInterval")
                          if k in timing}},
        },
        "protocolFeatures": {
            "optionalParameters": w["protocolFeatures"]["optionalParameters"],
            "mobileRobotActions": [
                {**_renamed(a, {"resultDescription": "actionResult"}),
                 "actionParameters": [{**x, "valueDataType": _NUMBER.get(x["valueDataType"],
                                                                         x["valueDataType"])}
                                      for x in a.get("actionParameters", [])],
                 "pauseAllowed": False, "cancelAllowed": a["actionType"] in ("pick", "drop")}
                for a in w["protocolFeatures"]["agvActions"]
            ],
        },
        "mobileRobotGeometry": {"envelopes2d": [
            {"envelope2dId": e["set"], "vertices": e["polygonPoints"]} for e in envelopes]},
        "loadSpecification": w.get("loadSpecification", {}),
    }  # fmt: skip
    return v3_factsheet.Factsheet.decode(_json(out))
