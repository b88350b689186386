"""The HTTP face of the live loop: a versioned JSON API (``/v1``, OpenAPI at ``/docs``) and the
live page (``/``).

Write endpoints (detections, tasks, poses) need ``Authorization: Bearer <token>``; reads do
not. Every refused message gets a 4xx with its reason in ``detail`` and is counted by kind in
``/v1/status``; the service keeps running.
"""

from __future__ import annotations

import contextlib
import math
import secrets
from collections.abc import AsyncIterator, Callable
from dataclasses import asdict
from importlib.resources import files
from typing import Annotated, Any

import numpy as np
from fastapi import Depends, FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from heatfleet.errors import InputError
from heatfleet.fleet.tasks import Task
from heatfleet.serve.fleet import Command
from heatfleet.serve.loop import field_to
from heatfleet.serve.service import LiveService, Rejected

API = "/v1"
Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class DetectionIn(_Body):
    """One detected person: time (s), world position (m), optional track id and confidence."""

    t: Finite
    x: Finite
    y: Finite
    track_id: int | None = Field(default=None, ge=0)
    confidence: float | None = Field(default=None, ge=0, le=1, allow_inf_nan=False)


class DetectionBatch(_Body):
    """A camera's detections; ``until``: it has reported everything before this time (default:
    its last detection's)."""

    camera: str
    until: Finite | None = None
    detections: list[DetectionIn]


class TaskIn(_Body):
    """A logistic task (released now unless ``release_s`` says otherwise)."""

    task_id: str = Field(min_length=1)
    origin: str
    destination: str
    priority: int = Field(default=1, ge=0)
    due_s: Finite
    release_s: Finite | None = None


class PoseIn(_Body):
    """A robot's pose at time ``t``, and its battery (s of driving) when it knows it."""

    t: Finite
    x: Finite
    y: Finite
    battery_s: float | None = Field(default=None, ge=0, allow_inf_nan=False)


class PlanIn(_Body):
    """A start and a goal (m)."""

    start: tuple[Finite, Finite]
    goal: tuple[Finite, Finite]


def _sparse(values: NDArray[Any], digits: int = 3) -> dict[str, list[Any]]:
    """Non-zero cells of ``[ny, nx]`` values as flat indices and values."""
    flat = values.ravel()
    cells = np.flatnonzero(flat)
    return {"cells": cells.tolist(), "values": np.round(flat[cells].astype(float), digits).tolist()}


def _dense(values: NDArray[np.floating], digits: int = 3) -> list[float | None]:
    """Row-major values, ``None`` where infinite."""
    flat = np.round(values.ravel().astype(float), digits)
    return [None if not math.isfinite(v) else v for v in flat.tolist()]


_BEARER = HTTPBearer(auto_error=False)


class _Writer:
    """The write endpoints' dependency: the bearer token, compared in constant time (a refusal
    counted as ``rejected_auth``)."""

    def __init__(self, token: str, count: Callable[[str], None]) -> None:
        self._token, self._count = token.encode(), count

    def __call__(
        self, cred: Annotated[HTTPAuthorizationCredentials | None, Depends(_BEARER)]
    ) -> None:
        if cred is None or not secrets.compare_digest(cred.credentials.encode(), self._token):
            self._count("auth")
            raise HTTPException(
                401, "a valid bearer token is required", {"WWW-Authenticate": "Bearer"}
            )


class BodyLimit:
    """ASGI middleware: a request body over ``max_bytes`` — declared by its Content-Length or
    streamed in chunks without one — is answered 413 (``refused()`` called) before the app
    sees it; a body is buffered up to ``max_bytes`` (and the chunk that crosses it)."""

    def __init__(self, app: ASGIApp, max_bytes: int, refused: Callable[[], None]) -> None:
        self.app, self.max_bytes, self.refused = app, max_bytes, refused

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length", b"")
        if declared.isdigit() and int(declared) > self.max_bytes:
            await self._refuse(scope, receive, send)
            return
        chunks: list[bytes] = []
        size, more = 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client left
                return
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            if size > self.max_bytes:
                await self._refuse(scope, receive, send)
                return
            more = message.get("more_body", False)
        await self.app(scope, _replay(b"".join(chunks), receive), send)

    async def _refuse(self, scope: Scope, receive: Receive, send: Send) -> None:
        self.refused()
        await JSONResponse({"detail": f"body over {self.max_bytes} bytes"}, 413)(
            scope, receive, send
        )


def _replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that gives the app the whole buffered ``body`` first, then the client's."""
    given = False

    async def again() -> Message:
        nonlocal given
        if given:
            return await receive()
        given = True
        return {"type": "http.request", "body": body, "more_body": False}

    return again


def create_app(service: LiveService, token: str) -> FastAPI:
    """The FastAPI app of a live service; ``token`` guards its write endpoints. The app's
    shutdown stops the service (its queued batches taken, its buffered frames written)."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        service.stop()  # on shutdown (SIGTERM too: uvicorn re-raises it once the app is down)

    app = FastAPI(title="heatfleet live loop", version="1", docs_url="/docs", lifespan=lifespan)
    limits = service.cfg.serve.limits

    def count(kind: str) -> None:
        with service.lock:
            service.counts[f"rejected_{kind}"] += 1

    writer = _Writer(token, count)

    app.add_middleware(BodyLimit, max_bytes=limits.body_max_bytes, refused=lambda: count("size"))

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        count("schema")
        first = exc.errors()[0] if exc.errors() else {"loc": (), "msg": "invalid body"}
        where = ".".join(str(p) for p in first.get("loc", ()))
        return JSONResponse(
            {"detail": f"{where}: {first.get('msg')}", "errors": len(exc.errors())}, 422
        )

    @app.exception_handler(Rejected)
    async def rejected(request: Request, exc: Rejected) -> JSONResponse:
        count(exc.kind)
        return JSONResponse({"detail": str(exc)}, exc.status)

    _routes_read(app, service)
    _routes_write(app, service, writer)
    return app


def _routes_write(app: FastAPI, service: LiveService, writer: Any) -> None:
    guard = [Depends(writer)]

    @app.post(f"{API}/detections", status_code=202, dependencies=guard)
    def detections(batch: DetectionBatch) -> dict[str, Any]:
        """Ingest one camera's detections."""
        rows = [
            (
                d.t,
                d.x,
                d.y,
                -1 if d.track_id is None else d.track_id,
                1.0 if d.confidence is None else d.confidence,
            )
            for d in batch.detections
        ]
        checked = service.check(batch.camera, rows, batch.until)
        return {"accepted": len(rows), "queued": service.submit(checked)}

    @app.post(f"{API}/tasks", status_code=201, dependencies=guard)
    def tasks(items: list[TaskIn]) -> dict[str, Any]:
        """Queue logistic tasks."""
        now = service.loop.t or 0
        new = [
            Task(
                i.task_id,
                now if i.release_s is None else i.release_s,
                i.origin,
                i.destination,
                i.priority,
                i.due_s,
            )
            for i in items
        ]
        with service.lock:
            try:
                service.fleet.add_tasks(new)
            except (InputError, ValueError) as exc:
                raise Rejected(422, getattr(exc, "reason", str(exc)), "task") from None
            return {"queued": len(new), "pending": len(service.fleet.pending)}

    @app.post(f"{API}/robots/{{robot_id}}/pose", dependencies=guard)
    def pose(robot_id: str, p: PoseIn) -> dict[str, Any]:
        """A robot's pose; answers its current command."""
        with service.lock:
            if robot_id not in service.fleet.robots:
                raise Rejected(404, f"unknown robot {robot_id!r}", "robot")
            try:
                service.fleet.pose(robot_id, p.t, p.x, p.y, p.battery_s)
            except ValueError as exc:
                raise Rejected(422, str(exc), "position") from None
            c = service.fleet.commands.get(robot_id)
            return {"command": None if c is None else _command(c)}


def _command(c: Command) -> dict[str, Any]:
    """A command as JSON (points as lists)."""
    return asdict(c)


def _frame_json(service: LiveService) -> dict[str, Any]:
    """The latest frame as JSON (404 before the first)."""
    with service.lock:
        f = service.loop.frame
        if f is None:
            raise HTTPException(404, "no frame yet")
        return {
            "t": f.t,
            "counts": _sparse(f.counts),
            "people": np.round(f.people, 3).tolist(),
            "unobserved": np.flatnonzero(f.unobserved.ravel()).tolist(),
            "cameras_down": list(f.cameras_down),
        }


def _forecast_json(service: LiveService, horizon: int) -> dict[str, Any]:
    """The latest beliefs at ``horizon`` s above 0.01 as JSON (404 before the first)."""
    with service.lock:
        b = service.loop.beliefs
        if b is None:
            raise HTTPException(404, "no forecast yet (a forecaster and q frames are needed)")
        if not 1 <= horizon <= b.shape[0]:
            raise Rejected(422, f"horizon must be in 1..{b.shape[0]}", "value")
        layer = np.where(b[horizon - 1] >= 0.01, b[horizon - 1], 0)
        return {"t": service.loop.t, "horizon": horizon, "beliefs": _sparse(layer)}


def _robots_json(service: LiveService) -> dict[str, Any]:
    """Every robot's pose, task, leg and command; the pending and done tasks."""
    with service.lock:
        f = service.fleet
        robots = []
        for r in f.robots.values():
            c = f.commands.get(r.robot_id)
            robots.append(
                {
                    "robot_id": r.robot_id,
                    "x": r.x,
                    "y": r.y,
                    "battery_s": r.battery_s,
                    "leg": r.leg,
                    "task_id": r.task.task_id if r.task else None,
                    "command": None if c is None else _command(c),
                }
            )
        return {"robots": robots, "pending": [t.task_id for t in f.pending], "done": list(f.done)}


def _routes_read(app: FastAPI, service: LiveService) -> None:
    """The read endpoints: the site and its state, the maps, the fields, plans, the robots."""
    _routes_site(app, service)
    _routes_maps(app, service)
    _routes_fields(app, service)
    _routes_plan(app, service)
    _routes_robots(app, service)


def _routes_site(app: FastAPI, service: LiveService) -> None:
    site = service.site

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def page() -> str:
        return files("heatfleet.serve").joinpath("page.html").read_text()

    @app.get(f"{API}/health")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    @app.get(f"{API}/status")
    def status() -> dict[str, Any]:
        return service.status()

    @app.get(f"{API}/site")
    def site_info() -> dict[str, Any]:
        """Grid, blocked cells, cameras, station groups, the prior."""
        return {
            "layout": site.layout.key,
            "grid": site.layout.grid.to_dict(),
            "blocked": np.flatnonzero(site.layout.blocked.ravel()).tolist(),
            "cameras": [c.to_dict() for c in site.cameras],
            "groups": {k: [list(p) for p in v] for k, v in site.groups.items()},
            "stations": {k: list(v) for k, v in site.layout.access.items()},
            "prior": _sparse(site.prior),
            "forecaster": service.cfg.serve.forecaster if site.forecaster else None,
        }

    @app.get(f"{API}/live")
    def live(horizon: int = 5) -> dict[str, Any]:
        """What the live page draws, in one answer: the frame, the forecast at ``horizon``,
        the robots and the status (null where there is none yet)."""
        answer: dict[str, Any] = {"status": service.status()}
        answer["frame"] = _frame_json(service) if service.loop.frame is not None else None
        has_forecast = service.loop.beliefs is not None
        answer["forecast"] = _forecast_json(service, horizon) if has_forecast else None
        answer["robots"] = _robots_json(service)
        return answer


def _routes_maps(app: FastAPI, service: LiveService) -> None:
    @app.get(f"{API}/frame")
    def frame() -> dict[str, Any]:
        """The latest heatmap frame: counts and unobserved cells (flat indices), people."""
        return _frame_json(service)

    @app.get(f"{API}/forecast")
    def forecast(horizon: int = 5) -> dict[str, Any]:
        """The latest forecast at ``horizon`` seconds: beliefs of the cells above 0.01."""
        return _forecast_json(service, horizon)

    @app.get(f"{API}/costmap")
    def costmap() -> dict[str, Any]:
        """The live cost map, row-major (null on obstacles)."""
        with service.lock:
            return {"t": service.loop.t, "cost": _dense(service.loop.cost)}


def _routes_fields(app: FastAPI, service: LiveService) -> None:
    site = service.site
    grid = site.layout.grid

    @app.get(f"{API}/fields")
    def goal_field(x: Finite, y: Finite) -> dict[str, Any]:
        """The Field D* field to the point ``(x, y)`` on the live cost map, ``[ny+1, nx+1]``
        (solved outside the service's lock: each second replaces the cost map, never changes
        it)."""
        with service.lock:
            t, cost = service.loop.t, service.loop.cost
        if t is None:
            raise HTTPException(404, "no frame yet")
        try:
            values = field_to(grid, cost, (x, y))
        except ValueError as exc:
            raise Rejected(422, str(exc), "position") from None
        return {"t": t, "shape": [grid.ny + 1, grid.nx + 1], "values": _dense(values)}

    @app.get(f"{API}/fields/{{group}}")
    def field(group: str) -> dict[str, Any]:
        """The Field D* field to a station group on the live cost map, ``[ny+1, nx+1]``."""
        with service.lock:
            if group not in site.groups:
                raise Rejected(
                    404, f"unknown group {group!r} (groups: {', '.join(site.groups)})", "group"
                )
            if service.loop.fields is None:
                raise HTTPException(404, "no frame yet")
            k = list(site.groups).index(group)
            return {
                "t": service.loop.t,
                "shape": [grid.ny + 1, grid.nx + 1],
                "values": _dense(service.loop.fields[k]),
            }


def _routes_plan(app: FastAPI, service: LiveService) -> None:
    @app.post(f"{API}/plan")
    def plan(body: PlanIn) -> dict[str, Any]:
        """The path from ``start`` to ``goal`` on the live cost, with its expected exposure."""
        with service.lock:
            try:
                p = service.loop.plan(body.start, body.goal)
            except ValueError as exc:
                raise Rejected(422, str(exc), "position") from None
        return {
            "t": service.loop.t,
            "waypoints": np.round(p.waypoints, 3).tolist(),
            "length_m": p.length_m,
            "expected_exposure": p.expected_exposure,
            "duration_s": p.duration_s,
        }


def _routes_robots(app: FastAPI, service: LiveService) -> None:
    @app.get(f"{API}/robots")
    def robots() -> dict[str, Any]:
        """Every robot's pose, task, leg and command; the pending and done tasks."""
        return _robots_json(service)

    @app.get(f"{API}/robots/{{robot_id}}/command")
    def command(robot_id: str) -> dict[str, Any]:
        """A robot's command for the current second."""
        with service.lock:
            if robot_id not in service.fleet.robots:
                raise Rejected(404, f"unknown robot {robot_id!r}", "robot")
            c = service.fleet.commands.get(robot_id)
            if c is None:
                raise HTTPException(404, "no command yet (no frame yet)")
            return _command(c)
