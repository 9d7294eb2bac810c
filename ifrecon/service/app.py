"""The HTTP/JSON API of ``ifrecon serve`` (FastAPI; the OpenAPI schema at ``/openapi.json``).

* ``GET /healthz`` — the process answers (no token needed);
* ``GET /readyz`` — every worker process has built every shipped robot's models (and how
  many workers were replaced, by why);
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
  (``?robot=xarm7&epsilon=50&interface=sip-puff&name=demo.csv``);
* a check, a lift and a job take ``"scene": {"obstacles": [...]}`` (the scene format of
  :mod:`ifrecon.robot.scene`, no meshes; an upload's ``?scene=`` as JSON text; a job's may
  name a scene file in its folder);
* ``POST /v1/jobs`` ``{"kind": "check"|"reconstruct", "path": "FOLDER", ...options}``, or a
  zip/tar archive of the files (``Content-Type: application/zip``, ``application/x-tar``,
  ``application/gzip``) with the options in the query, extracted under ``data_dir/uploads/``
  (:mod:`ifrecon.service.archive`);
  ``GET /v1/jobs`` (every job), ``GET /v1/jobs/{id}``, ``GET /v1/jobs/{id}/results``,
  ``DELETE /v1/jobs/{id}`` — every demonstration file of a folder under ``data_dir``
  (:mod:`ifrecon.service.jobs`), run through :func:`ifrecon.batch.map` in the pool; with a
  ``topics`` (``features``) map, every episode of the ROS bags (LeRobot datasets) the path
  is or holds, the archive's included (the map inline, or a TOML file in the archive);
* ``GET /v1/results/{id}/view`` — a job's result (ids as its results list them) as the page
  ``ifrecon view --html`` makes: a check's input, a lift or an export's episode with its raw
  as the ghost (a recording's episodes read again from it).

The work runs in a pool of worker processes (``workers``), never in the event loop; each
worker keeps the robot models it has built. A call over ``time_limit`` [s] is 504 and its
worker is killed and replaced, as is the worker of a client that hangs up before its answer.
With a token every endpoint but ``/healthz`` needs
``Authorization: Bearer TOKEN`` (401 without it; compared in constant time). A body over
``max_body`` bytes is 413; bad input is 422 with the message the command line prints.
"""

# no "from __future__ import annotations": FastAPI reads the endpoints' annotations (Request)
# as objects, and they are imported inside create_app (the service extra is optional)
import asyncio
import hmac
import json
import math
import os
import shutil
import uuid
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from ifrecon.core.params import ReconstructionParams
from ifrecon.core.untrusted import PARSE_ERRORS
from ifrecon.exceptions import BadInput, MissingDependency
from ifrecon.service import schema, work
from ifrecon.service.archive import ARCHIVES
from ifrecon.service.pool import TimedOut, WorkerDied, WorkerPool
from ifrecon.version import __version__

UPLOADS = {"text/csv": ".csv", "application/octet-stream": ".npz"}
"""Content types of an uploaded demonstration file, and the file type each is read as."""

_CHECK_QUERY = ("robot", "frame", "solver", "search", "self_collision", "table", "interface",
                "name", "scene")
_PARAMS = tuple(ReconstructionParams.__dataclass_fields__)
_RECONSTRUCT_QUERY = ("robot", "frame", "solver", "interface", "name", "format", "scene",
                      *_PARAMS)
_JOB_KEYS = ("kind", "path", "robot", "frame", "solver", "search", "self_collision", "table",
             "interface", "params", "scene", "format", "lift", "task", "topics", "features")
_JOB_QUERY = tuple(k for k in _JOB_KEYS if k not in ("path", "params")) + _PARAMS
JOB_KINDS = ("check", "reconstruct", "export")
"""What a job does to each of its files: as ``ifrecon check``, ``reconstruct``, ``export``."""


def create_app(*, token: str | None = None, workers: int = 1,
               max_body: int = 64 * 1024 * 1024, time_limit: float | None = 300.0,
               data_dir: str | Path | None = None, max_extract: int = 1024 * 1024 * 1024,
               max_members: int = 10_000) -> Any:
    """The FastAPI application (module docstring).

    Args:
        token: The bearer token every endpoint but ``/healthz`` needs, or None for none.
        workers: Worker processes for the checks.
        max_body: The largest request body [bytes].
        time_limit: The longest a request's work may take [s] (None: no limit).
        data_dir: The folder jobs read from (and write under ``jobs/``, and an uploaded
            archive is extracted under ``uploads/``), with the jobs' database; None: no jobs.
        max_extract: The most an uploaded archive may hold once extracted [bytes].
        max_members: The most members (files and folders) an uploaded archive may hold.
    """
    try:
        from fastapi import Depends, FastAPI, HTTPException, Request
        from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
    except ImportError as err:
        raise MissingDependency("ifrecon serve", "service") from err
    from ifrecon.core.interface import BUILTIN
    from ifrecon.robot.model import shipped_robots
    from ifrecon.service.jobs import (
        CANCELLED,
        FINISHED,
        INTERRUPTED,
        JobNotFound,
        JobStore,
        run_job,
    )

    data = None if data_dir is None else Path(data_dir).resolve()
    state: dict[str, Any] = {"tasks": {}}

    @asynccontextmanager
    async def lifespan(app: Any) -> Any:
        pool = WorkerPool(workers, work.warm, (shipped_robots(),))
        state["pool"] = pool
        pool.start()
        state["store"] = None if data is None else JobStore(data)
        try:
            yield
        finally:
            pool.closing()  # the jobs' cancelled calls kill their workers: none replaced
            running = dict(state["tasks"])
            for task in running.values():
                task.cancel()
            await asyncio.gather(*running.values(), return_exceptions=True)
            for job in running:  # stopped with the server, not by a user: said so
                if state["store"].get(job)["status"] not in FINISHED:
                    state["store"].stop(job, "interrupted", INTERRUPTED)
            pool.close()
            if state["store"] is not None:
                state["store"].close()

    app = FastAPI(title="ifrecon", version=__version__, lifespan=lifespan,
                  description="Interface-aware reconstruction of assistive-robot "
                  "demonstrations: lifts and feasibility checks on the real arm's kinematics.")

    @app.exception_handler(Exception)
    async def internal(request: Request, err: Exception) -> Any:
        """A bug: said as one in JSON (uvicorn logs its traceback), and the server stays up."""
        return JSONResponse({"detail": f"internal error: {type(err).__name__}: {err}"},
                            status_code=500)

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

    async def body(request: Request) -> bytes:
        """The body, counted as it arrives (a chunked one has no length to check first).

        Checked here rather than in an HTTP middleware: Starlette's wraps the connection's
        messages, and a client's going away (see ``disconnected``) is then not seen.
        """
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > max_body:
            raise too_large(int(length))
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
        except BadInput as err:  # an archive over a limit is 413 (service/archive.py)
            raise HTTPException(413 if getattr(err, "too_large", False) else 422, str(err)
                                ) from None
        except TimedOut as err:
            raise HTTPException(504, str(err)) from None
        except WorkerDied as err:
            raise HTTPException(503, str(err)) from None
        except Exception as err:  # a bug: said as one, and the server stays up
            raise HTTPException(500, f"internal error: {type(err).__name__}: {err}") from None

    async def request_payload(request: Request, query: tuple[str, ...], decode: bool = True
                              ) -> dict[str, Any]:
        """The request's options and demonstration: a JSON body, or a file and a query.

        Without ``decode`` a JSON body is left as its bytes (``"json"``) for the worker to
        decode: the event loop, which every request shares, then only moves bytes.
        """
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
        fmt = query_options(request, ("format",)).get("format")
        if not decode:
            return {"json": raw} if fmt is None else {"json": raw, "format": fmt}
        try:
            payload = json.loads(raw)
        except PARSE_ERRORS:  # not JSON, or nested too deep to parse
            raise HTTPException(422, "request: the body is not JSON; expected an object "
                                "with 'demonstration' and its options") from None
        if not isinstance(payload, dict):
            raise HTTPException(422, "request: the body is not a JSON object")
        payload.pop("upload", None)  # only an uploaded file sets it
        if fmt is not None:
            payload["format"] = fmt
        return payload

    async def answer(kind: str, request: Request, query: tuple[str, ...]) -> Any:
        """The worker's answer, encoded there (JSON, or the CSV of ``?format=csv``).

        A client that goes away before it is answered gets its work stopped: the worker's
        call is cancelled (so the worker is replaced) rather than left to run for no one.
        """
        payload = await request_payload(request, query, decode=False)
        call = asyncio.ensure_future(run(work.served, kind, payload))
        gone = asyncio.ensure_future(disconnected(request))
        try:
            await asyncio.wait({call, gone}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            gone.cancel()
        if not call.done():
            call.cancel()
            await asyncio.gather(call, return_exceptions=True)
            return Response(status_code=499)  # nobody reads it: nginx's "client closed"
        media, content = call.result()
        return Response(content, media_type=media)

    async def disconnected(request: Request) -> None:
        """Return once the client has closed its connection (looked at 4 times a second)."""
        while not await request.is_disconnected():
            await asyncio.sleep(0.25)

    @app.get("/healthz")
    async def healthz() -> dict[str, str]:
        """The process answers."""
        return {"status": "ok"}

    @app.get("/readyz", dependencies=[Depends(authorised)])
    async def readyz() -> Any:
        """Every shipped robot's models are built in every worker; workers replaced, by why."""
        pool = state["pool"]
        if pool.ready < workers:
            return JSONResponse({"status": "warming", "workers": pool.ready,
                                 "replaced": pool.replaced}, status_code=503)
        return {"status": "ready", "workers": workers, "replaced": pool.replaced}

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

    @app.post("/v1/check", dependencies=[Depends(authorised)], openapi_extra=schema.CHECK)
    async def check(request: Request) -> Any:
        """Can the arm execute this trajectory? The report of ``ifrecon check --json``."""
        return await answer("check", request, _CHECK_QUERY)

    @app.post("/v1/reconstruct", dependencies=[Depends(authorised)],
              openapi_extra=schema.RECONSTRUCT)
    async def reconstruct(request: Request) -> Any:
        """Lift a demonstration: the lifted one, its decision log, with a robot its check."""
        return await answer("reconstruct", request, _RECONSTRUCT_QUERY)

    def jobs() -> Any:
        if state["store"] is None:
            raise HTTPException(409, "this server runs no jobs: start it with --data-dir DIR "
                                "(the folder jobs read from and write under)")
        return state["store"]

    @app.post("/v1/jobs", status_code=202, dependencies=[Depends(authorised)],
              openapi_extra=schema.JOB)
    async def submit(request: Request) -> Any:
        """Run every demonstration file of a folder under --data-dir: the job's state."""
        store = jobs()
        root = store.folder
        kind_of = request.headers.get("content-type", "").split(";")[0].strip().lower()
        archive = ARCHIVES.get(kind_of)
        if archive is not None:  # the options in the query, as with a file's upload
            payload = query_options(request, _JOB_QUERY)
        else:
            payload = await request_payload(request, ())
            if "upload" in payload:  # a 'format' is checked with the options: export's
                raise HTTPException(422, "request: a job takes a JSON body with 'kind' and "
                                    "'path', or an archive (Content-Type application/zip, "
                                    "application/x-tar or application/gzip) with the options "
                                    "in the query")
        unknown = sorted(set(payload) - set(_JOB_KEYS))
        if unknown:
            raise HTTPException(422, f"request: unknown key {unknown[0][:80]!r}; expected "
                                f"{', '.join(_JOB_KEYS)}")
        kind = payload.get("kind")
        if kind not in JOB_KINDS:
            raise HTTPException(422, f"request: 'kind' is {str(kind)[:80]!r}; expected "
                                "'check', 'reconstruct' or 'export'")
        options = {k: v for k, v in payload.items() if k not in ("kind", "path")}
        if archive is not None:
            for key, what in (("scene", "a scene"), ("topics", "a topic map"),
                              ("features", "a feature map")):
                if isinstance(options.get(key), str) and options[key].lstrip().startswith("{"):
                    try:  # a query's inline object is JSON text; a file's name stays a name
                        options[key] = json.loads(options[key])
                    except PARSE_ERRORS:
                        raise HTTPException(422, f"request: query parameter {key!r} is not "
                                            f"JSON; expected {what} file's name in the "
                                            f"archive or {what} object") from None
        try:
            validate_options(kind, options)
        except BadInput as err:
            raise HTTPException(422, str(err)) from None
        upload = None
        if archive is not None:
            upload = root / "uploads" / uuid.uuid4().hex
            raw = await body(request)
        try:
            if upload is not None:
                await run(work.unpack, raw, archive, str(upload), max_extract, max_members)
                top = list(upload.iterdir())
                # an archive of one folder (zip -r study.zip study): the job is of that folder
                inner = top[0].name if len(top) == 1 and top[0].is_dir() else ""
                payload["path"] = f"{upload.relative_to(root)}/{inner}".rstrip("/")
            return await queue(store, kind, payload, options, upload)
        except BaseException:  # refused, over the time limit (its worker killed mid-way:
            if upload is not None:  # it could not clean up) or the server stopping: a job
                shutil.rmtree(upload, ignore_errors=True)  # not made keeps nothing
            raise

    async def queue(store: Any, kind: str, payload: dict[str, Any], options: dict[str, Any],
                    upload: Path | None) -> Any:
        """The job of ``payload['path']``'s files (or recordings' episodes), started."""
        from ifrecon.io import demo_files

        root = store.folder
        key = "topics" if "topics" in options else "features" if "features" in options \
            else None
        try:
            folder = inside_data(root, payload.get("path"))
            if key is not None:
                if upload is not None and isinstance(options[key], str):
                    options[key] = await run(work.map_file, options[key], key, str(folder))
                found = work.recordings_in(folder, key)
            else:
                found = demo_files(folder)
            if isinstance(options.get("scene"), str):
                work.served_scene(options["scene"], "scene", str(
                    folder if folder.is_dir() else folder.parent))
        except (BadInput, HTTPException) as err:
            raise HTTPException(getattr(err, "status_code", 422), unsaid(
                str(err.detail if isinstance(err, HTTPException) else err), root, upload)
                ) from None
        outside = [f for f in found if not f.resolve().is_relative_to(root)]
        if outside:  # a link out of the data folder: the server reads nothing beyond it
            raise HTTPException(403, f"request: {outside[0].relative_to(root)} links outside "
                                "the server's --data-dir")
        for f in found:
            if key is not None and f.is_dir() and any(
                    not g.resolve().is_relative_to(root) for g in f.rglob("*")):
                raise HTTPException(403, f"request: {f.relative_to(root)} holds a link "
                                    "outside the server's --data-dir")
        files = [str(f.relative_to(root)) for f in found]
        recorded, outputs, unread = None, None, dict[str, str]()
        if key is not None:
            recorded, files, outputs, unread = await read_recordings(found, options, root,
                                                                     upload)
        name = str(folder.relative_to(root)) if folder != root else "."
        job = store.create(kind, name, options, files + list(unread))
        for entry, message in unread.items():  # a recording that could not be read
            store.finished(job, entry, None, None, message)
        task = asyncio.create_task(run_job(store, state["pool"], job, files, options,
                                           time_limit, recorded, outputs))
        state["tasks"][job] = task
        task.add_done_callback(lambda _: state["tasks"].pop(job, None))
        return store.get(job)

    def unsaid(message: str, root: Path, upload: Path | None) -> str:
        """``message`` with its files named under the data folder (its place is the server's).

        An archive's files are named as in the archive.
        """
        if upload is not None:
            message = message.replace(f"{upload}/", "").replace(str(upload), "the archive")
        return message.replace(f"{root}/", "")

    async def read_recordings(found: list[Path], options: dict[str, Any], root: Path,
                              upload: Path | None
                              ) -> tuple[list[Any], list[str], list[str], dict[str, str]]:
        """The recordings' episodes, each recording read in a worker (as many at once).

        Returns the episodes, their names, a reconstruct's files for them
        (``episode_000.csv``; of several recordings ``NAME/episode_000.csv``), and the
        recordings that could not be read, with their messages (when none could, the
        first is the answer: 422).
        """
        read = await asyncio.gather(*(run(work.recording, str(f), options) for f in found),
                                    return_exceptions=True)
        stems = [f.stem if f.is_file() else f.name for f in found]
        if len(set(stems)) < len(stems):  # run1.bag beside run1.mcap: the names kept
            stems = [f.name for f in found]
        episodes, files, outputs, unread = [], [], [], {}
        for f, stem, got in zip(found, stems, read, strict=True):
            if isinstance(got, HTTPException):
                unread[str(f.relative_to(root))] = unsaid(str(got.detail), root, upload)
                continue
            if isinstance(got, BaseException):
                raise got
            for k, demo in enumerate(got):
                episodes.append(demo)
                files.append(os.path.relpath(str(demo.source), root))
                outputs.append(f"{stem}/episode_{k:03d}.csv" if len(found) > 1
                               else f"episode_{k:03d}.csv")
        if not episodes:
            status = next(g.status_code for g in read if isinstance(g, HTTPException))
            raise HTTPException(status, next(iter(unread.values())))
        return episodes, files, outputs, unread

    def inside_data(data: Path, path: Any) -> Path:
        if not isinstance(path, str) or not path:
            raise BadInput(f"request: 'path' is {str(path)[:80]!r}; expected a folder under "
                           "the server's --data-dir")
        try:
            folder = (data / path).resolve()
        except (OSError, ValueError, RuntimeError):
            raise BadInput(f"request: 'path' {path[:200]!r} cannot be resolved") from None
        if not folder.is_relative_to(data):
            raise HTTPException(403, f"request: 'path' {path[:200]!r} is outside the server's "
                                "--data-dir; give a folder under it")
        try:
            exists = folder.exists()
        except OSError as err:  # a name too long for the file system, say
            raise BadInput(f"request: 'path' {path[:200]!r} cannot be read ({err.strerror})"
                           ) from None
        if not exists:
            raise HTTPException(404, f"request: 'path' {path[:200]!r}: no such folder under "
                                "the server's --data-dir")
        return folder

    @app.get("/v1/jobs", dependencies=[Depends(authorised)])
    async def job_list() -> Any:
        """Every job's status and progress, the newest first."""
        return {"jobs": jobs().all()}

    @app.get("/v1/jobs/{job}", dependencies=[Depends(authorised)])
    async def job_state(job: str) -> Any:
        """A job's status and progress (files done, failed, total)."""
        try:
            return jobs().get(job)
        except JobNotFound as err:
            raise HTTPException(404, str(err)) from None

    @app.get("/v1/jobs/{job}/results", dependencies=[Depends(authorised)])
    async def job_results(job: str) -> Any:
        """Each file's status and result (the report; for reconstruct the file written)."""
        try:
            return {"job": jobs().get(job), "results": jobs().results(job)}
        except JobNotFound as err:
            raise HTTPException(404, str(err)) from None

    @app.get("/v1/results/{result}/view", dependencies=[Depends(authorised)],
             response_class=HTMLResponse)
    async def view(result: str, robot: str | None = None) -> Any:
        """A job's result on the arm: the self-contained page of ``ifrecon view --html``.

        A lift's output is shown with its raw demonstration as the ghost; a check's input
        alone (an episode of a recording is read again from it with the job's map); an
        export's episode as the dataset holds it, with its raw as the ghost. ``robot`` is
        needed when the job named none (a paper lift); a job's own robot is the one shown.
        The page is made once, in a worker, and kept beside the job's outputs.
        """
        store = jobs()
        try:
            job, entry = store.result(result)
        except JobNotFound as err:
            raise HTTPException(404, str(err)) from None
        if entry["status"] != "done":
            raise HTTPException(409, f"result {result} is {entry['status']}"
                                + (f" ({entry['error'][:200]})" if entry["error"] else "")
                                + ": only a done result has a view")
        options = dict(job["options"])
        if robot is not None and options.get("robot") not in (None, robot):
            raise HTTPException(422, f"result {result} is of a job on {options['robot']}: it "
                                f"is viewed on that arm (no ?robot=, or ?robot="
                                f"{options['robot']})")
        arm = options.get("robot") or robot
        if arm is None:
            raise HTTPException(422, "the job named no robot: give one, ?robot=xarm7")
        page = store.folder / "jobs" / job["id"] / "views" / f"{result}-{arm}.html"
        if not page.is_file():
            page.parent.mkdir(parents=True, exist_ok=True)
            output = entry["output"] if job["kind"] == "reconstruct" else None
            try:
                await run(work.view_page, job["kind"], str(store.folder / entry["file"]),
                          None if output is None else str(store.folder / output), options,
                          arm, str(store.folder / job["path"]), str(page),
                          f"ifrecon: {entry['file']}")
            except HTTPException as err:
                if not page.is_file():  # else another request made it meanwhile: served
                    raise HTTPException(err.status_code, str(err.detail).replace(
                        f"{store.folder}/", "")) from None
        return FileResponse(page, media_type="text/html")

    @app.delete("/v1/jobs/{job}", dependencies=[Depends(authorised)])
    async def cancel(job: str) -> Any:
        """Cancel a queued or running job: the files not finished are not run."""
        store = jobs()
        try:
            status = store.get(job)["status"]
        except JobNotFound as err:
            raise HTTPException(404, str(err)) from None
        if status in FINISHED:
            raise HTTPException(409, f"job {job} is {status} already")
        task = state["tasks"].pop(job, None)
        if task is not None:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
        status = store.get(job)["status"]
        if status in FINISHED:
            raise HTTPException(409, f"job {job} is {status}: it finished before it could be "
                                "cancelled")
        store.stop(job, "cancelled", CANCELLED)
        return store.get(job)

    return app


def validate_options(kind: str, options: dict[str, Any]) -> None:
    """A job's options, checked before it is queued (so that no file fails for them).

    Raises:
        BadInput: an option of the wrong type or value, named.
    """
    name = options.get("robot")
    from ifrecon.robot.model import shipped_robots

    if kind == "check" and name is None:
        raise BadInput("request: 'robot' is None; a check needs a robot name, e.g. 'xarm7'")
    for key in ("format", "lift", "task"):
        if kind != "export" and options.get(key) is not None:
            raise BadInput(f"request: {key!r} is an export job's option ('kind': 'export')")
    if kind == "export":
        from ifrecon.io.exports import EXPORTERS

        if options.get("format") not in EXPORTERS:
            raise BadInput(f"request: 'format' is {str(options.get('format'))[:80]!r}; an "
                           f"export job needs one of {', '.join(EXPORTERS)}")
        work.export_lift(options)
        if options.get("task") is not None and not isinstance(options["task"], str):
            raise BadInput("request: 'task' is not a string; expected a task label")
    if "topics" in options and "features" in options:
        raise BadInput("request: 'topics' (a bag's topic map) or 'features' (a LeRobot "
                       "dataset's feature map), not both")
    if name is not None and name not in shipped_robots():
        raise BadInput(f"request: robot {str(name)[:80]!r} is not served; expected one of "
                       f"{', '.join(shipped_robots())}")
    work.served_interface(options.get("interface"), "interface")
    work.params(options.get("params"))
    for key, kinds in (("frame", str), ("solver", str), ("search", bool),
                       ("self_collision", bool)):
        value = options.get(key)
        if value is not None and not isinstance(value, kinds):
            raise BadInput(f"request: {key!r} is {str(value)[:80]!r}; expected "
                           f"{'true or false' if kinds is bool else 'a name'}")
    table = options.get("table")
    if table is not None and (isinstance(table, bool) or not isinstance(table, int | float)):
        raise BadInput(f"request: 'table' is {str(table)[:80]!r}; expected a height [m] or null")
    scene = options.get("scene")
    if scene is not None and not isinstance(scene, str):  # a file's name is checked with
        work.served_scene(scene)                          # the job's folder
    if scene is not None and name is None:
        raise BadInput("request: 'scene' needs 'robot' (the arm kept clear of it)")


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
