"""The web server: the page, a REST API with its OpenAPI document, and a WebSocket stream.

:func:`create_app` serves one :class:`~agvtwin.gui.live.Source` (a live run or a replay).
Reading is open to clients on the same machine (loopback) and needs the token from anywhere
else; every action needs the token, sent as ``Authorization: Bearer TOKEN`` or
``X-Agvtwin-Token: TOKEN`` (the page takes it from its address, ``/?token=TOKEN``). Bad
requests get a 4xx answer whose ``detail`` says what to do, and change nothing.

The stream (``/api/stream``) sends a ``hello`` with the AGVs' names, then a ``frame`` every
:data:`FRAME_SECONDS`: the clock and every AGV's pose and state; each AGV's planned path, the
closed zones, the waiting strategy and who the AGVs are (``vehicles``: each one's
manufacturer and serial number as :func:`~agvtwin.gui.view.vehicle_label` writes them) only
when they changed since the last frame; new log lines; the KPIs twice a second. Everything
it sends is strict JSON (:mod:`agvtwin.strict_json`): a number in the twin that is not
finite goes out as ``null``, never as a bare ``Infinity`` that the page's parser would drop
the frame for.
"""

from __future__ import annotations

import asyncio
import hmac
import io
import json
from collections.abc import Mapping
from importlib import resources
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Query, Request, WebSocket
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field
from starlette.websockets import WebSocketDisconnect

from agvtwin.errors import AgvtwinError, ParameterError
from agvtwin.floor.render import render_floor
from agvtwin.gui import view
from agvtwin.gui.live import ReadOnlyError, Source, check_speed
from agvtwin.strict_json import dumps

FRAME_SECONDS = 0.1
"""Seconds between stream frames (10 Hz)."""
KPI_FRAMES = 5
"""Frames between KPI updates in the stream (twice a second)."""
LOOPBACK = {"127.0.0.1", "::1", "localhost"}
"""Clients (and ``Host`` names) of this machine: they may view without the token."""
LOG_LINES = 200
"""Log lines at most in one frame (a burst beyond it: the oldest are left out)."""


class StrictJSONResponse(JSONResponse):
    """Every answer of the API, as strict JSON (non-finite numbers as ``null``)."""

    def render(self, content: Any) -> bytes:
        """The body: :func:`~agvtwin.strict_json.dumps`, compact, in UTF-8."""
        return dumps(content, ensure_ascii=False, separators=(",", ":")).encode("utf-8")


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class MissionRequest(_Body):
    """A mission to add: from station ``origin`` to station ``destination``."""

    origin: str
    destination: str


class ZoneRequest(_Body):
    """A zone ``[row, column]`` of the floor's zone grid."""

    zone: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]]


class ClockRequest(_Body):
    """Change the clock: ``speed`` (times real time), ``paused``, or (a replay) jump to ``t``."""

    speed: Annotated[float, Field(allow_inf_nan=False)] | None = None
    paused: bool | None = None
    t: Annotated[float, Field(allow_inf_nan=False)] | None = None


def create_app(source: Source, token: str | None = None) -> FastAPI:
    """The app serving ``source``; ``token`` guards actions (None: no actions at all)."""
    app = FastAPI(
        title="agvtwin",
        summary="Watch and steer an AGV fleet through its digital twin.",
        version="0.1.0",
        default_response_class=StrictJSONResponse,
    )
    picture = render_floor(source.floor, plain=True)
    buffer = io.BytesIO()
    picture.save(buffer, format="PNG")
    map_png = buffer.getvalue()
    floor = view.floor_view(source.floor, source.stations, source.chargers, picture.size)
    static = resources.files("agvtwin.gui") / "static"

    def given_token(request: Request) -> str | None:
        auth = request.headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip()
        return request.headers.get("x-agvtwin-token") or request.query_params.get("token")

    def valid(candidate: str | None) -> bool:
        if token is None or candidate is None:
            return False
        return hmac.compare_digest(candidate.encode(), token.encode())

    def local(client: str, headers: Mapping[str, str]) -> bool:
        """A client on this machine that asked for this machine by name: another web page
        the operator has open cannot read the fleet through DNS rebinding, nor, for the
        stream, from its own origin."""
        if client not in LOOPBACK or _hostname(headers.get("host", "")) not in LOOPBACK:
            return False
        origin = headers.get("origin")
        return origin is None or _hostname(origin.split("://")[-1]) in LOOPBACK

    def viewer(request: Request) -> None:
        host = request.client.host if request.client else ""
        if not local(host, request.headers) and not valid(given_token(request)):
            raise HTTPException(
                401,
                "viewing from another machine needs the token that `agvtwin serve` printed: "
                "add ?token=TOKEN to the address",
            )

    def operator(request: Request) -> None:
        if token is None:
            raise HTTPException(403, "this server was started without a token: it takes no actions")
        if not valid(given_token(request)):
            raise HTTPException(
                401,
                "actions need the token that `agvtwin serve` printed: send it as "
                "'Authorization: Bearer TOKEN' or open the page with ?token=TOKEN",
            )

    def known_agv(agv: str) -> str:
        if agv not in source.names:
            raise HTTPException(404, f"unknown AGV {agv!r}; the fleet is {', '.join(source.names)}")
        return agv

    @app.exception_handler(RequestValidationError)
    async def _malformed(request: Request, exc: RequestValidationError) -> JSONResponse:
        # where and what, without echoing the input (a NaN in it would not even be JSON)
        detail = [{"loc": list(e["loc"]), "msg": e["msg"], "type": e["type"]} for e in exc.errors()]
        return StrictJSONResponse({"detail": detail}, status_code=422)

    @app.exception_handler(ReadOnlyError)
    async def _read_only(request: Request, exc: ReadOnlyError) -> JSONResponse:
        return StrictJSONResponse({"detail": str(exc)}, status_code=409)

    @app.exception_handler(ParameterError)
    async def _bad(request: Request, exc: ParameterError) -> JSONResponse:
        return StrictJSONResponse({"detail": str(exc)}, status_code=400)

    @app.exception_handler(AgvtwinError)
    async def _refused(request: Request, exc: AgvtwinError) -> JSONResponse:
        return StrictJSONResponse({"detail": str(exc)}, status_code=409)

    see = [Depends(viewer)]
    act = [Depends(operator)]

    @app.get("/", include_in_schema=False)
    def page() -> FileResponse:
        return FileResponse(str(static / "index.html"))

    @app.get("/api", include_in_schema=False)
    def api_page() -> FileResponse:
        return FileResponse(str(static / "api.html"))

    app.mount("/static", StaticFiles(directory=str(static)), name="static")

    @app.get("/api/token", dependencies=act, tags=["clock"])
    def check_token() -> dict[str, Any]:
        """Whether the token is the one that may act (401 if not): the page asks at start."""
        return {"token": "valid"}

    @app.get("/api/floor", dependencies=see, tags=["floor"])
    def get_floor() -> dict[str, Any]:
        """The zone grid, its free zones, the stations and the map picture's address."""
        return floor

    @app.get("/api/floor/map.png", dependencies=see, tags=["floor"])
    def get_map() -> Response:
        """The map, with :data:`~agvtwin.floor.render.MARGIN_ZONES` zones round the grid."""
        return Response(map_png, media_type="image/png")

    @app.get("/api/floor/graph", dependencies=see, tags=["floor"])
    def get_graph() -> dict[str, Any]:
        """The zone graph now (eq. 1): its free zones and edges, as ``[row, column]``."""
        with source.lock:
            snap, _, _ = source.view()
        graph = source.floor.graph
        closed = set(snap.blocked) | set(snap.closed)
        edges = [
            [list(graph.zone(int(i))), list(graph.zone(int(j)))]
            for i, j in graph.edges().tolist()
            if graph.zone(int(i)) not in closed and graph.zone(int(j)) not in closed
        ]
        return {"blocked": view.zone_list(snap.blocked), "closed": view.zone_list(snap.closed),
                "edges": edges}  # fmt: skip

    @app.get("/api/stations", dependencies=see, tags=["floor"])
    def get_stations() -> list[dict[str, Any]]:
        """The stations and chargers."""
        return list(floor["stations"])

    @app.get("/api/agvs", dependencies=see, tags=["fleet"])
    def get_agvs() -> list[dict[str, Any]]:
        """Every AGV as the twin knows it: who it is (``manufacturer`` and ``serial_number``,
        VDA 5050's identity, None until known; ``vehicle`` the two for people), pose, zone,
        status, charge, mission, path, fault, alarm."""
        snap, _, _ = source.view()
        return [view.agv_detail(a, source.battery_wh) for a in snap.agvs.values()]

    @app.get("/api/agvs/{agv}", dependencies=see, tags=["fleet"])
    def get_agv(agv: str) -> dict[str, Any]:
        """One AGV, by its name in the twin (the fields of ``GET /api/agvs``)."""
        known_agv(agv)
        snap, _, _ = source.view()
        if agv not in snap.agvs:
            raise HTTPException(404, f"the twin has not heard from {agv} yet")
        return view.agv_detail(snap.agvs[agv], source.battery_wh)

    @app.get("/api/missions", dependencies=see, tags=["missions"])
    def get_missions() -> list[dict[str, Any]]:
        """The missions released so far: waiting, assigned or delivered."""
        return [view.mission_detail(m) for m in source.missions()]

    @app.get("/api/kpis", dependencies=see, tags=["twin"])
    def get_kpis() -> dict[str, Any]:
        """Throughput, missions, mean mission time, alarms, utilisation."""
        snap, _, _ = source.view()
        return view.kpis(snap, source.summary(), len(source.missions()))

    @app.get("/api/summary", dependencies=see, tags=["twin"])
    def get_summary() -> dict[str, Any]:
        """Everything the twin and its services measured so far."""
        summary: dict[str, Any] = json.loads(dumps(source.summary(), default=str))
        return summary

    @app.get("/api/events", dependencies=see, tags=["twin"])
    def get_events(after: Annotated[int, Query(ge=0)] = 0) -> list[dict[str, Any]]:
        """The log: events after number ``after`` (state reports and paths left out)."""
        return source.events_after(after)

    @app.get("/api/heatmap", dependencies=see, tags=["twin"])
    def get_heatmap() -> dict[str, Any]:
        """AGV-seconds spent in each zone so far."""
        return view.heat(source.heat())

    @app.get("/api/clock", dependencies=see, tags=["clock"])
    def get_clock() -> dict[str, Any]:
        """The twin's time, speed, whether it is paused, and the speed it achieves."""
        return source.clock()

    @app.post("/api/clock", dependencies=act, tags=["clock"])
    def set_clock(body: ClockRequest) -> dict[str, Any]:
        """Pause or go on, change the speed (0.1x to 50x), or jump to a time (a replay)."""
        if body.speed is None and body.paused is None and body.t is None:
            raise HTTPException(400, "give speed, paused or t")
        if body.t is not None and source.live:  # all checked before anything changes
            raise ReadOnlyError("a live run cannot seek: open a recorded history with --replay")
        if body.speed is not None:
            check_speed(body.speed)
            source.set_speed(body.speed)
        if body.paused is not None:
            source.set_paused(body.paused)
        if body.t is not None:
            source.seek(float(body.t))
        return source.clock()

    @app.post("/api/missions", dependencies=act, status_code=201, tags=["missions"])
    def add_mission(body: MissionRequest) -> dict[str, Any]:
        """Add a mission between two stations, released now."""
        return {"id": source.add_mission(body.origin, body.destination)}

    @app.post("/api/zones/block", dependencies=act, tags=["floor"])
    def block(body: ZoneRequest) -> dict[str, Any]:
        """Close a zone to AGVs: the twin regenerates the graph and the fleet replans (409,
        and nothing stored, if an operator blocked it already)."""
        source.block((body.zone[0], body.zone[1]), True)
        return {"blocked": list(body.zone)}

    @app.post("/api/zones/unblock", dependencies=act, tags=["floor"])
    def unblock(body: ZoneRequest) -> dict[str, Any]:
        """Open a zone an operator closed (409, and nothing stored, if it is not blocked)."""
        source.block((body.zone[0], body.zone[1]), False)
        return {"unblocked": list(body.zone)}

    @app.post("/api/agvs/{agv}/pause", dependencies=act, tags=["fleet"])
    def pause(agv: str) -> dict[str, Any]:
        """Stop an AGV where it is; it keeps its mission (409 if it is paused already)."""
        source.pause_agv(known_agv(agv), True)
        return {"agv": agv, "paused": True}

    @app.post("/api/agvs/{agv}/resume", dependencies=act, tags=["fleet"])
    def resume(agv: str) -> dict[str, Any]:
        """Let a paused AGV go on (409 if it is not paused)."""
        source.pause_agv(known_agv(agv), False)
        return {"agv": agv, "paused": False}

    @app.post("/api/agvs/{agv}/charge", dependencies=act, status_code=202, tags=["fleet"])
    def charge(agv: str) -> dict[str, Any]:
        """Send an AGV to the nearest free charger (after its mission, if it has one); 409 if
        it is charging, on its way to a charger, or asked to charge already."""
        source.charge(known_agv(agv))
        return {"agv": agv, "charge": "requested"}

    @app.websocket("/api/stream")
    async def stream(ws: WebSocket) -> None:
        host = ws.client.host if ws.client else ""
        if not local(host, ws.headers) and not valid(ws.query_params.get("token")):
            await ws.close(code=1008)
            return
        await ws.accept()
        await ws.send_text(dumps({"type": "hello", "names": list(source.names),
                                  "states": view.STATES, "clock": source.clock()}))  # fmt: skip
        state = _StreamState()
        loop = asyncio.get_running_loop()
        due = loop.time()
        try:
            while True:
                frame = await asyncio.to_thread(_frame, source, state)
                await ws.send_text(dumps(frame, separators=(",", ":")))
                due = max(due + FRAME_SECONDS, loop.time())  # 10 Hz, however long a frame took
                await asyncio.sleep(due - loop.time())
        except (WebSocketDisconnect, RuntimeError):
            return

    return app


class _StreamState:
    """What one client was sent already (for the deltas)."""

    def __init__(self) -> None:
        self.frames = 0
        self.paths: dict[str, tuple[Any, ...]] = {}
        self.closed: tuple[Any, ...] | None = None
        self.waiting: list[Any] | None = None
        self.seq = 0
        self.rewound = 0
        self.order: list[str] | None = None
        self.vehicles: dict[str, str] = {}


def _frame(source: Source, state: _StreamState) -> dict[str, Any]:
    """The next frame for one client (see the module docstring)."""
    clock = source.clock()
    snap, poses, waiting = source.view()
    geometry = source.floor.graph.geometry
    frame: dict[str, Any] = {
        "type": "frame",
        "clock": clock,
        "agvs": view.agv_rows(snap, poses, geometry, source.battery_wh),
    }
    order = [p.agv for p in poses]
    if order != state.order:  # the AGVs the rows are of (a replay learns of them as it goes)
        state.order = frame["order"] = order
    changed = {}
    for name, agv in snap.agvs.items():
        if state.paths.get(name) != agv.path:
            state.paths[name] = agv.path
            changed[name] = [list(z) for z in agv.path]
    if changed:
        frame["paths"] = changed
    labels = view.vehicle_labels(snap)
    if labels != state.vehicles:
        frame["vehicles"] = {n: v for n, v in labels.items() if state.vehicles.get(n) != v}
        state.vehicles = labels
    closed = (tuple(sorted(snap.blocked)), tuple(sorted(snap.closed)))
    if closed != state.closed:
        state.closed = closed
        frame["blocked"] = view.zone_list(snap.blocked)
        frame["closed"] = view.zone_list(snap.closed)
    waits = [[name, list(w), list(c)] for name, w, c in waiting]
    if waits != state.waiting:
        state.waiting = waits
        frame["waiting"] = waits
    rewound = int(clock.get("rewound", 0))
    if rewound != state.rewound:  # a replay went back in time: the log starts again
        state.rewound, state.seq = rewound, 0
        frame["reset"] = True
    lines = source.events_after(state.seq)
    if lines:
        state.seq = int(lines[-1]["seq"])
        frame["events"] = lines[-LOG_LINES:]
    if state.frames % KPI_FRAMES == 0:
        frame["kpis"] = view.kpis(snap, source.summary(), len(source.missions()))
    state.frames += 1
    return frame


def _hostname(host: str) -> str:
    """The name in a ``Host`` header or an origin: without the port and IPv6 brackets."""
    host = host.split("/")[0].strip().lower()
    if host.startswith("["):
        return host[1 : host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host
