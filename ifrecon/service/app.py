"""The HTTP/JSON API of ``ifrecon serve`` (FastAPI; the OpenAPI schema at ``/openapi.json``).

* ``GET /healthz`` — the process answers (no token needed);
* ``GET /readyz`` — every worker process has built every shipped robot's models;
* ``GET /v1/version``, ``GET /v1/robots``, ``GET /v1/robots/{name}`` (joints, limits [rad,
  rad/s, rad/s²], home, tool frame), ``GET /v1/interfaces``;
* ``POST /v1/check`` — ``{"demonstration": {"time": [...], "position": [[x, y, z], ...],
  "orientation": [[qx, qy, qz, qw], ...]}, "robot": "xarm7", "frame": null, "solver":
  "active-set", "search": true, "self_collision": true, "table": 0.0}`` → the report that
  ``ifrecon check --json`` prints;
* ``POST /v1/reconstruct`` — ``{"demonstration": {... "gripper": [...], "mode": [...],
  "interface": "sip-puff"}, "params": {"epsilon": 100, "delta": 0.02}, "robot": null}`` →
  the lifted ``demonstration`` (the same shape), the ``reconstruction`` (what ``ifrecon
  reconstruct --json`` prints: segments, boundaries, the merge log) and with a robot the
  lifted demonstration's ``feasibility`` report; ``?format=csv`` → the CSV ``ifrecon
  reconstruct`` writes;
* either POST takes a file instead: ``Content-Type: text/csv`` (a CSV file) or
  ``application/octet-stream`` (an NPZ file), with the options as query parameters
  (``?robot=xarm7&epsilon=50&interface=sip-puff&name=demo.csv``).
The work runs in a pool of worker processes (``workers``), never in the event loop; each
worker keeps the robot models it has built. A call over ``time_limit`` [s] is 504 and its
worker is killed and replaced. With a token every endpoint but ``/healthz`` needs
``Authorization: Bearer TOKEN`` (401 without it; compared in constant time). A body over
``max_body`` bytes is 413; bad input is 422 with the message the command line prints.
"""

# no "from __future__ import annotations": FastAPI reads the endpoints' annotations (Request)
# as objects, and they are imported inside create_app (the service extra is optional)
import hmac
import json
import math
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from ifrecon.core.params import ReconstructionParams
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.service import work
from ifrecon.service.pool import TimedOut, WorkerDied, WorkerPool
from ifrecon.version import __version__

UPLOADS = {"text/csv": ".csv", "application/octet-stream": ".npz"}
"""Content types of an uploaded demonstration file, and the file type each is read as."""

_CHECK_QUERY = ("robot", "frame", "solver", "search", "self_collision", "table", "interface",
                "name")
_PARAMS = tuple(ReconstructionParams.__dataclass_fields__)
_RECONSTRUCT_QUERY = ("robot", "frame", "solver", "interface", "name", "format", *_PARAMS)

def create_app(*, token: str | None = None, workers: int = 1,
               max_body: int = 64 * 1024 * 1024, time_limit: float | None = 300.0) -> Any:
    """The FastAPI application (module docstring).

    Args:
        token: The bearer token every endpoint but ``/healthz`` needs, or None for none.
        workers: Worker processes for the checks.
        max_body: The largest request body [bytes].
        time_limit: The longest a request's work may take [s] (None: no limit).
    """
    try:
        from fastapi import Depends, FastAPI, HTTPException, Request
        from fastapi.responses import JSONResponse, Response
    except ImportError as err:
        raise MissingDependency("ifrecon serve", "service") from err
    from ifrecon.core.interface import BUILTIN
    from ifrecon.robot.model import shipped_robots
    state: dict[str, Any] = {}

    @asynccontextmanager
    async def lifespan(app: Any) -> Any:
        pool = WorkerPool(workers, work.warm, (shipped_robots(),))
        state["pool"] = pool
        pool.start()
        try:
            yield
        finally:
            pool.close()

    app = FastAPI(title="ifrecon", version=__version__, lifespan=lifespan,
                  description="Interface-aware reconstruction of assistive-robot "
                  "demonstrations: lifts and feasibility checks on the real arm's kinematics.")

    def authorised(request: Request) -> None:
        if token is None:
            return
        given = request.headers.get("authorization", "")
        if not hmac.compare_digest(given.encode(), f"Bearer {token}".encode()):
            raise HTTPException(401, "a bearer token is needed: Authorization: Bearer TOKEN",
                                headers={"WWW-Authenticate": "Bearer"})

    def too_large(size: int) -> HTTPException:
        return HTTPException(413, f"the body is {size} bytes or more; at most {max_body} are "
                             "accepted (ifrecon serve --max-body-mb)")

    @app.middleware("http")
    async def limit_body(request: Request, call_next: Any) -> Any:
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > max_body:
            return JSONResponse({"detail": too_large(int(length)).detail}, status_code=413)
        return await call_next(request)

    async def body(request: Request) -> bytes:
        """The body, counted as it arrives (a chunked one has no length to check first)."""
        chunks, size = [], 0
        async for chunk in request.stream():
            size += len(chunk)
            if size > max_body:
                raise too_large(size)
            chunks.append(chunk)
        return b"".join(chunks)

    async def run(fn: Any, *args: Any) -> Any:
        try:
            return await state["pool"].run(fn, *args, timeout=time_limit)
        except BadInput as err:
            raise HTTPException(422, str(err)) from None
        except TimedOut as err:
            raise HTTPException(504, str(err)) from None
        except WorkerDied as err:
            raise HTTPException(503, str(err)) from None
        except Exception as err:  # a bug: said as one, and the server stays up
            raise HTTPException(500, f"internal error: {type(err).__name__}: {err}") from None

    async def request_payload(request: Request, query: tuple[str, ...]) -> dict[str, Any]:
        """The request's options and demonstration: a JSON body, or a file and a query."""
        kind = request.headers.get("content-type", "application/json").split(";")[0]
        kind = kind.strip().lower()
        raw = await body(request)
        if kind in UPLOADS:
            payload = query_options(request, query)
            name = Path(str(payload.pop("name", None) or f"upload{UPLOADS[kind]}")).name[:200]
            payload["upload"] = (raw, UPLOADS[kind], name)
            return payload
        if kind not in ("application/json", ""):
            raise HTTPException(415, f"Content-Type {kind[:80]!r}: expected application/json, "
                                "text/csv (a CSV file) or application/octet-stream (an NPZ "
                                "file)")
        try:
            payload = json.loads(raw)
        except ValueError:
            raise HTTPException(422, "request: the body is not JSON; expected an object "
                                "with 'demonstration' and its options") from None
        if not isinstance(payload, dict):
            raise HTTPException(422, "request: the body is not a JSON object")
        payload.pop("upload", None)  # only an uploaded file sets it
        fmt = query_options(request, ("format",)).get("format")
        if fmt is not None:
            payload["format"] = fmt
        return payload

    @app.get("/healthz")
    async def healthz() -> dict[str, str]:
        """The process answers."""
        return {"status": "ok"}

    @app.get("/readyz", dependencies=[Depends(authorised)])
    async def readyz() -> Any:
        """Every shipped robot's models are built in every worker."""
        ready = state["pool"].ready
        if ready < workers:
            return JSONResponse({"status": "warming", "workers": ready}, status_code=503)
        return {"status": "ready", "workers": workers}

    @app.get("/v1/version", dependencies=[Depends(authorised)])
    async def version() -> dict[str, str]:
        """The server's version."""
        return {"version": __version__}

    @app.get("/v1/robots", dependencies=[Depends(authorised)])
    async def robots() -> dict[str, list[str]]:
        """The robots served."""
        return {"robots": shipped_robots()}

    @app.get("/v1/robots/{name}", dependencies=[Depends(authorised)])
    async def robot(name: str) -> Any:
        """One robot's joints, limits, home and tool frame."""
        if name not in shipped_robots():
            raise HTTPException(404, f"no robot {name!r}; served: "
                                f"{', '.join(shipped_robots())}")
        return await run(work.robot_facts, name)

    @app.get("/v1/interfaces", dependencies=[Depends(authorised)])
    async def interfaces() -> dict[str, list[str]]:
        """The interfaces ifrecon ships."""
        return {"interfaces": sorted(BUILTIN)}

    @app.post("/v1/check", dependencies=[Depends(authorised)])
    async def check(request: Request) -> Any:
        """Can the arm execute this trajectory? The report of ``ifrecon check --json``."""
        return await run(work.check, await request_payload(request, _CHECK_QUERY))

    @app.post("/v1/reconstruct", dependencies=[Depends(authorised)])
    async def reconstruct(request: Request) -> Any:
        """Lift a demonstration: the lifted one, its decision log, with a robot its check."""
        payload = await request_payload(request, _RECONSTRUCT_QUERY)
        fmt = payload.get("format", "json")
        if fmt not in ("json", "csv"):
            raise HTTPException(422, f"request: 'format' is {str(fmt)[:80]!r}; expected json "
                                "or csv")
        answer = await run(work.reconstruct, payload)
        if isinstance(answer, bytes):
            return Response(answer, media_type="text/csv")
        return answer

    return app


def query_options(request: Any, allowed: tuple[str, ...]) -> dict[str, Any]:
    """A request's query parameters as the options a JSON body would give.

    ``search`` and ``self_collision`` are ``true``/``false``; ``table`` a height [m] or
    ``none``; the lift's parameters (``epsilon``, ``delta`` …) numbers, gathered in ``params``.

    Raises:
        HTTPException: 422 naming an unknown parameter or a value of the wrong kind.
    """
    from fastapi import HTTPException

    out: dict[str, Any] = {}
    lift: dict[str, Any] = {}
    for key, value in request.query_params.items():
        if key not in allowed:
            raise HTTPException(422, f"query parameter {key[:80]!r} is unknown here; expected "
                                f"{', '.join(allowed) or 'none'}")
        if key in ("search", "self_collision"):
            if value.lower() not in ("true", "false", "1", "0"):
                raise HTTPException(422, f"query parameter {key!r} is {value[:80]!r}; "
                                    "expected true or false")
            out[key] = value.lower() in ("true", "1")
        elif key == "table" or key in _PARAMS:
            if key == "table" and value.lower() in ("none", "null"):
                out[key] = None
                continue
            try:
                number = float(value)
            except ValueError:
                number = math.nan
            if not math.isfinite(number):
                raise HTTPException(422, f"query parameter {key!r} is {value[:80]!r}; "
                                    "expected a finite number")
            if key == "epsilon" and number == int(number):
                lift[key] = int(number)
            elif key in _PARAMS:
                lift[key] = number
            else:
                out[key] = number
        else:
            out[key] = value
    if lift:
        out["params"] = lift
    return out


__all__ = ["UPLOADS", "create_app"]
