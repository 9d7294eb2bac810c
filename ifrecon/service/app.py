"""The HTTP/JSON API of ``ifrecon serve`` (FastAPI; the OpenAPI schema at ``/openapi.json``).

* ``GET /healthz`` — the process answers (no token needed);
* ``GET /readyz`` — the worker processes have built every shipped robot's models;
* ``GET /v1/version``, ``GET /v1/robots``, ``GET /v1/robots/{name}`` (joints, limits [rad,
  rad/s, rad/s²], home, tool frame), ``GET /v1/interfaces``;
* ``POST /v1/check`` — ``{"demonstration": {"time": [...], "position": [[x, y, z], ...],
  "orientation": [[qx, qy, qz, qw], ...]}, "robot": "xarm7", "frame": null, "solver":
  "active-set", "search": true, "self_collision": true, "table": 0.0}`` → the report that
  ``ifrecon check --json`` prints.

The checks run in a pool of worker processes (``workers``), never in the event loop; each
worker keeps the robot models it has built. With a token every endpoint but ``/healthz``
needs ``Authorization: Bearer TOKEN`` (401 without it; compared in constant time). A body
over ``max_body`` bytes is 413; bad input is 422 with the message the command line prints.
"""

# no "from __future__ import annotations": FastAPI reads the endpoints' annotations (Request)
# as objects, and they are imported inside create_app (the service extra is optional)
import asyncio
import hmac
from concurrent.futures import ProcessPoolExecutor
from contextlib import asynccontextmanager
from typing import Any

from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.service import work
from ifrecon.version import __version__


def create_app(*, token: str | None = None, workers: int = 1,
               max_body: int = 64 * 1024 * 1024) -> Any:
    """The FastAPI application (module docstring).

    Args:
        token: The bearer token every endpoint but ``/healthz`` needs, or None for none.
        workers: Worker processes for the checks.
        max_body: The largest request body [bytes].
    """
    try:
        from fastapi import Depends, FastAPI, HTTPException, Request
        from fastapi.responses import JSONResponse
    except ImportError as err:
        raise MissingDependency("ifrecon serve", "service") from err
    from ifrecon.core.interface import BUILTIN
    from ifrecon.robot.model import shipped_robots

    state: dict[str, Any] = {"ready": False}

    @asynccontextmanager
    async def lifespan(app: Any) -> Any:
        pool = ProcessPoolExecutor(max_workers=workers)
        state["pool"] = pool
        loop = asyncio.get_running_loop()
        warming = [loop.run_in_executor(pool, work.warm, shipped_robots())
                   for _ in range(workers)]

        async def ready() -> None:
            await asyncio.gather(*warming)
            state["ready"] = True
        task = asyncio.create_task(ready())
        try:
            yield
        finally:
            task.cancel()
            pool.shutdown(wait=False, cancel_futures=True)

    app = FastAPI(title="ifrecon", version=__version__, lifespan=lifespan,
                  description="Interface-aware reconstruction of assistive-robot "
                  "demonstrations: feasibility checks on the real arm's kinematics.")

    def authorised(request: Request) -> None:
        if token is None:
            return
        given = request.headers.get("authorization", "")
        if not hmac.compare_digest(given.encode(), f"Bearer {token}".encode()):
            raise HTTPException(401, "a bearer token is needed: Authorization: Bearer TOKEN",
                                headers={"WWW-Authenticate": "Bearer"})

    @app.middleware("http")
    async def limit_body(request: Request, call_next: Any) -> Any:
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > max_body:
            return JSONResponse({"detail": f"the body is {int(length)} bytes; at most "
                                 f"{max_body} are accepted"}, status_code=413)
        return await call_next(request)

    async def run(fn: Any, *args: Any) -> Any:
        loop = asyncio.get_running_loop()
        try:
            return await loop.run_in_executor(state["pool"], fn, *args)
        except BadInput as err:
            raise HTTPException(422, str(err)) from None

    @app.get("/healthz")
    async def healthz() -> dict[str, str]:
        """The process answers."""
        return {"status": "ok"}

    @app.get("/readyz", dependencies=[Depends(authorised)])
    async def readyz() -> Any:
        """Every shipped robot's models are built in every worker."""
        if not state["ready"]:
            return JSONResponse({"status": "warming"}, status_code=503)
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
        try:
            payload = await request.json()
        except ValueError:
            raise HTTPException(422, "request: the body is not JSON; expected an object "
                                "with 'demonstration' and 'robot'") from None
        if not isinstance(payload, dict):
            raise HTTPException(422, "request: the body is not a JSON object")
        return await run(work.check, payload)

    return app


__all__ = ["create_app"]
