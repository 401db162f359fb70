"""VDA 5050 3.0.0: one module per message (``order``, ``instant_actions``, ``state``,
``connection``, ``visualization``, ``factsheet``, ``zone_set``, ``responses``).

The models are strict where 2.x's are lax: a number sent as a string ("80") or a boolean sent
as 0/1 is refused, as the official schemas refuse it. Where a 3.0 object is the same as in
2.1 the model is 2.1's, made strict.

What changed from 2.1 that matters to a master control (section numbers of the 3.0 text):

- Topics (4.3): two new ones from the master to the vehicle, ``zoneSet`` (zone sets, 6.4.2) and
  ``responses`` (answers to the requests a vehicle states in its ``state``, 6.9); the topic
  prefix is ``vda5050/v3/...``. "AGV" is "mobile robot" everywhere (``agvPosition`` ->
  ``mobileRobotPosition``, ``agvActions`` -> ``mobileRobotActions``, ``agvGeometry`` ->
  ``mobileRobotGeometry``, ``vehicleConfig`` -> ``mobileRobotConfiguration``).
- connection (6.5, 7.7): ``CONNECTIONBROKEN`` is ``CONNECTION_BROKEN``; new ``HIBERNATING``
  (after the instant action ``startHibernation``: connected but sending no states, answering
  only ``stopHibernation``), so missing states from such a vehicle are no fault.
- order (6.1, 7.3): edges have no ``startNodeId``/``endNodeId`` (edge ``n`` joins the nodes of
  sequence ids ``n-1`` and ``n+1``, 6.1.1); no ``zoneSetId`` (the zone set ENABLED on the vehicle
  for the map applies); ``*Description`` -> ``*Descriptor`` on nodes, edges and actions, and a
  new ``orderDescription``; ``allowedDeviationXY`` is an ellipse ``{a, b, theta}`` (6.6.2.1);
  node positions lose ``mapDescription``; edges: ``maxSpeed`` -> ``maximumSpeed``,
  ``maxHeight`` -> ``maximumMobileRobotHeight``, ``minHeight`` ->
  ``minimumLoadHandlingDeviceHeight``, ``rotationAllowed`` gone and
  ``reachOrientationBeforeEntering`` new, ``orientationType`` is GLOBAL or TANGENTIAL;
  a trajectory's ``degree`` and ``knotVector`` are optional (1 and uniform), knots in [0, 1];
  corridors: ``corridorRefPoint`` -> ``corridorReferencePoint`` (``KINEMATIC_CENTER``), new
  ``releaseRequired`` and ``releaseLossBehavior`` (STOP, RETURN: 6.1.5, 6.6.10). Actions:
  blocking type SINGLE (drive, but no other action), ``retriable`` (6.2.2); an instant action's
  blocking type is always NONE (6.2.1).
- state (6.6, 7.8): ``agvPosition`` -> ``mobileRobotPosition`` with ``localized`` for
  ``positionInitialized`` (false comes with a FATAL ``LOCALIZATION_ERROR``); ``batteryState`` ->
  ``powerSupply`` (``batteryCharge`` -> ``stateOfCharge``, ``reach`` -> ``range``, new
  ``batteryCurrent``); ``zoneSetId`` -> ``zoneSets`` (every stored zone set and whether it is
  ENABLED); instant actions are reported in the required ``instantActionStates`` (kept until
  ``clearInstantActions``), zone actions in ``zoneActionStates``, not in ``actionStates``; new
  ``zoneRequests``, ``edgeRequests`` (below), ``plannedPath`` and ``intermediatePath`` (6.8);
  action statuses PAUSED and RETRIABLE (``retry``/``skipRetry`` instant actions), and
  ``resultDescription`` -> ``actionResult``; error levels WARNING, URGENT, CRITICAL (stopped,
  takes a new order), FATAL (takes none) (6.6.5.1), and error translations; ``eStop`` ->
  ``activeEmergencyStop`` without AUTOACK; operating modes STARTUP and INTERVENED are new,
  TEACHIN is TEACH_IN (6.6.6).
- visualization (6.7, 7.9): the header is required, and ``referenceStateHeaderId`` names the
  state it belongs to.
- factsheet (6.10, 7.10): the header is required; every ``max*``/``min*`` name is spelled out
  (``speedMax`` -> ``maximumSpeed``, ``maxStringLens`` -> ``maximumStringLengths``,
  ``maxArrayLens`` -> ``maximumArrayLengths``, ``minOrderInterval`` -> ``minimumOrderInterval``,
  ...); kinematics, class, localization, navigation and wheel types are extensible strings
  (``DIFFERENTIAL``, ``FREELY_NAVIGATING``, ...); ``typeSpecification.supportedZones`` lists the
  zone types the vehicle understands; each action says ``pauseAllowed`` and ``cancelAllowed``,
  may have scope ZONE, and its ``blockingTypes`` is a list again (2.1's schema accepted none).

How a vehicle is given zones and asks to enter a RELEASE zone (the master's side of it):

1. What the vehicle understands: its factsheet's ``typeSpecification.supportedZones``; a
   vehicle that does not list RELEASE must not be given RELEASE zones (6.4, 7.10).
   ``maximumArrayLengths["zoneSet.zones"]`` caps the zones per set.
2. How it learns zones: only the master makes and sends zone sets (6.4, 6.4.2). The preferred
   way is the ``zoneSet`` topic (one ``ZoneSet``: ``mapId``, a globally unique ``zoneSetId``,
   the zones, each a simple polygon of at least three vertices, counter-clockwise, 7.6); every
   vehicle that supports zones takes it. Large sets may instead be fetched by the vehicle after
   the instant action ``downloadZoneSet`` (``zoneSetId``, ``zoneSetDownloadLink``, optional
   ``zoneSetHash``). A set's content never changes: a changed set needs a new ``zoneSetId``; a
   set sent again under a known id is not taken and the vehicle reports a WARNING
   ``DUPLICATE_ZONE_SET`` (6.4.2).
3. Enabling: a newly received set is DISABLED. The instant action ``enableZoneSet``
   (``zoneSetId``) enables it and disables the other sets of the same map (at most one ENABLED
   per ``mapId``); ``deleteZoneSet`` removes one (6.2.3.1, Table 5). The vehicle reports every
   stored set in ``state.zoneSets`` as ``{zoneSetId, mapId, zoneSetStatus: ENABLED|DISABLED}``
   (7.8). Orders carry no ``zoneSetId`` in 3.0.
4. Request (vehicle -> master, ``state``): before entering a RELEASE zone, even one that
   released nodes of its order lie in, the vehicle adds to ``state.zoneRequests`` a
   ``{requestId, requestType: ACCESS, zoneId, zoneSetId, requestStatus: REQUESTED}``; it picks
   when, asks only for zones of ENABLED sets (possibly of another map), and needs every RELEASE
   zone covering an area granted before entering it. ``requestId`` is unique among the
   vehicle's active requests, zone and edge requests alike (6.4.3, 6.6.10). A vehicle in
   INTERVENED drops all its zone requests and asks for none; clearing an order drops every
   request (6.6.6, 6.6.7).
5. Answer (master -> vehicle, ``responses``): ``responses: [{requestId, grantType,
   leaseExpiry?}]``, one response per request, ``grantType`` GRANTED (may enter; until
   ``leaseExpiry`` if given, which is sent only with GRANTED), QUEUED (received, wait, do not
   enter), REJECTED (do not enter; the vehicle may drop the request) or REVOKED (a grant
   withdrawn). A lease is extended by sending GRANTED again for the same ``requestId`` with a
   later ``leaseExpiry`` (6.4.3, 6.9, 7.5). No answer in time: the vehicle does not enter.
6. The vehicle acknowledges by setting ``requestStatus`` (GRANTED, ...) in its state. While it
   is inside the zone it keeps the request, GRANTED; it removes the request once it has left
   the zone: that removal is what frees the zone (6.4.3).
7. Revoked or expired: outside the zone, a REVOKED request is removed and an expired one is
   reported EXPIRED, and the zone is not entered. Inside the zone, the vehicle reports a
   warning and follows the zone's ``releaseLossBehavior`` (6.4.1.1): STOP (stops where it is
   and reports the CRITICAL error ``RELEASE_LOST`` with the ``zoneId``, kept until it is out
   of the zone or granted again), EVACUATE (leaves the zone, keeping the request until it is
   out) or CONTINUE (drives on along its path, keeping the request; if the order ends inside,
   it waits there for a new order). 6.9 adds that a vehicle whose operation had started sets
   ``requestStatus`` to REVOKED or EXPIRED and keeps the request until its loss behaviour is
   done. The master shall treat a revoked request as still GRANTED until the vehicle reports
   it REVOKED (6.4.3). For the master, then: a RELEASE zone is held by a vehicle from its grant
   until that vehicle's request is gone from its state and no ``RELEASE_LOST`` for the zone
   remains; a revocation frees nothing by itself.
8. Corridors work the same way (6.6.10): an edge whose ``corridor.releaseRequired`` is true
   may be left only after an ``edgeRequests`` entry ``{requestId, requestType: CORRIDOR,
   edgeId, sequenceId, requestStatus}`` is GRANTED on ``responses``; only base edges may be
   granted; on revocation or expiry the vehicle follows ``corridor.releaseLossBehavior`` (STOP
   or RETURN to the trajectory); it removes the request when it no longer needs the corridor.

Where the 3.0 text and schemas disagree (the models follow the schemas): 6.4.3 names the
response field ``responseType``, 7.5 and the schema ``grantType``; 6.9 lists QUEUED as a
``requestStatus``, the state schema does not; 7.3 names the edge field
``maximumRotationSpeed``, the schema ``maxRotationSpeed``; 6.4.1.1 lets a RELEASE zone leave
out ``releaseLossBehavior`` (default STOP), 7.6 and the schema require it.
"""

from pydantic import ConfigDict

from agvtwin.adapters.vda5050 import common

VERSION = "3.0.0"
MAJOR = "v3"

STRICT = ConfigDict(strict=True)
"""The configuration that makes a model strict (used where a 3.0 model reuses a 2.1 one)."""


class Message(common.Message):
    """A VDA 5050 3.0 object: as every version's, but strict about JSON types."""

    model_config = STRICT


class Header(common.Header):
    """The header of every 3.0 message (the same fields as 2.x's), strict about JSON types."""

    model_config = STRICT
