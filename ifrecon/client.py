"""A Python client of ``ifrecon serve`` (httpx, the ``service`` extra).

>>> from ifrecon.client import Client
>>> with Client("http://127.0.0.1:8321") as server:              # doctest: +SKIP
...     report = server.check("demo.csv", robot="xarm7")          # ifrecon check --json's dict
...     lifted = server.reconstruct(demo, epsilon=50).demo        # a Demonstration
...     job = server.submit_job("check", "recordings", robot="xarm7")
...     server.wait(job, timeout=600)["status"]                   # 'done'

A demonstration is sent as JSON (a :class:`~ifrecon.core.demonstration.Demonstration` or a
:class:`~ifrecon.core.trajectory.PoseTrajectory`) or as the file itself (a ``.csv`` or
``.npz`` path: uploaded, read by the server with the library's readers). The server's errors
are raised as :class:`~ifrecon.exceptions.ServiceError` with its message:
:class:`~ifrecon.exceptions.RequestRefused` (a :class:`~ifrecon.exceptions.BadInput`) for a
4xx, :class:`~ifrecon.exceptions.ServiceTimedOut` for its time limit (504).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, NamedTuple

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.trajectory import PoseTrajectory
from ifrecon.exceptions import (
    BadParameter,
    MissingDependency,
    RequestRefused,
    ServiceError,
    ServiceTimedOut,
)
from ifrecon.service.work import demonstration, demonstration_json

FINISHED = ("done", "failed", "cancelled", "interrupted")
"""Job statuses that no longer change."""


class Reconstructed(NamedTuple):
    """What ``POST /v1/reconstruct`` answers.

    Attributes:
        demo: The lifted demonstration.
        reconstruction: What ``ifrecon reconstruct --json`` prints (segments, boundaries, the
            merge log).
        feasibility: With a robot, the lifted demonstration's report (``ifrecon check
            --json``'s); None without.
    """

    demo: Demonstration
    reconstruction: dict[str, Any]
    feasibility: dict[str, Any] | None


class Client:
    """A connection to an ifrecon server.

    Args:
        url: The server, e.g. ``http://127.0.0.1:8321``.
        token: Its bearer token, if it has one.
        timeout: The longest to wait for one answer [s] (the server's own limit is
            ``--time-limit``).
    """

    def __init__(self, url: str = "http://127.0.0.1:8321", token: str | None = None,
                 timeout: float = 330.0) -> None:
        try:
            import httpx
        except ImportError as err:
            raise MissingDependency("ifrecon.client", "service") from err
        self.url = url.rstrip("/")
        headers = {} if token is None else {"Authorization": f"Bearer {token}"}
        self._httpx = httpx
        self._http = httpx.Client(base_url=self.url, headers=headers, timeout=timeout)

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self._http.close()

    def _call(self, method: str, path: str, **kwargs: Any) -> Any:
        try:
            response = self._http.request(method, path, **kwargs)
        except self._httpx.TimeoutException as err:
            raise ServiceTimedOut(None, f"{self.url}{path}: no answer within the client's "
                                  f"timeout ({err})") from None
        except self._httpx.TransportError as err:
            raise ServiceError(None, f"cannot reach {self.url} ({err})") from None
        if response.status_code < 400:
            return response
        try:
            detail = response.json().get("detail", response.text)
        except ValueError:
            detail = response.text
        if not isinstance(detail, str):  # FastAPI's own validation errors are lists
            detail = str(detail)
        status = response.status_code
        if status == 504:
            raise ServiceTimedOut(status, detail)
        if 400 <= status < 500:
            raise RequestRefused(status, detail)
        raise ServiceError(status, detail)

    def _send(self, path: str, demo: Any, options: dict[str, Any], lift: bool,
              query: dict[str, Any] | None = None) -> Any:
        # None leaves an option to the server's default, but a table of None is no table
        given = {k: v for k, v in options.items() if v is not None or k == "table"}
        if isinstance(demo, str | Path):
            file = Path(demo)
            suffix = file.suffix.lower()
            if suffix not in (".csv", ".npz"):
                raise BadParameter("demo", str(demo), "a Demonstration, a PoseTrajectory or "
                                   "a .csv or .npz file")
            try:
                data = file.read_bytes()
            except OSError as err:
                raise BadParameter("demo", str(demo), f"a readable file ({err})") from None
            params = given.pop("params", {})
            flat = {k: _query(v) for k, v in (given | params | (query or {})).items()}
            kind = "text/csv" if suffix == ".csv" else "application/octet-stream"
            return self._call("POST", path, content=data, params=flat | {"name": file.name},
                              headers={"content-type": kind})
        if isinstance(demo, Demonstration):
            body = demonstration_json(demo) if lift else {
                k: getattr(demo, k).tolist() for k in ("time", "position", "orientation")}
        elif isinstance(demo, PoseTrajectory) and not lift:
            body = {k: getattr(demo, k).tolist() for k in ("time", "position", "orientation")}
        else:
            raise BadParameter("demo", type(demo).__name__, "a Demonstration (a lift needs its "
                               "gripper and modes) or a .csv or .npz file" if lift else
                               "a Demonstration, a PoseTrajectory or a .csv or .npz file")
        return self._call("POST", path, json=given | {"demonstration": body}, params=query)

    def ready(self) -> bool:
        """Whether every worker has built the robots' models (``/readyz``)."""
        try:
            return bool(self._http.get("/readyz").status_code == 200)
        except self._httpx.TransportError:
            return False

    def robots(self) -> list[str]:
        """The robots the server serves."""
        out: list[str] = self._call("GET", "/v1/robots").json()["robots"]
        return out

    def check(self, demo: Demonstration | PoseTrajectory | str | Path, robot: str, *,
              frame: str | None = None, solver: str | None = None,
              search: bool | None = None, self_collision: bool | None = None,
              table: float | None = 0.0) -> dict[str, Any]:
        """The report of ``ifrecon check --json`` for ``demo`` on ``robot``.

        Args:
            demo: The trajectory, or a ``.csv`` / ``.npz`` file to upload.
            robot: A robot the server serves.
            frame: The frame the poses are of (default: the tool's).
            solver: The IK's QP backend (default ``active-set``).
            search: Search paths before calling it infeasible (default True).
            self_collision: Check the arm's links against each other (default True).
            table: Height of the table plane [m] in the base frame; None for no table.
        """
        options = {"robot": robot, "frame": frame, "solver": solver, "search": search,
                   "self_collision": self_collision, "table": table}
        out: dict[str, Any] = self._send("/v1/check", demo, options, False).json()
        return out

    def reconstruct(self, demo: Demonstration | str | Path, *, robot: str | None = None,
                    frame: str | None = None, solver: str | None = None,
                    interface: str | None = None, **params: Any) -> Reconstructed:
        """``demo`` lifted by the server (with ``robot``: kinematics-aware, and checked).

        Args:
            demo: The demonstration, or a ``.csv`` / ``.npz`` file to upload.
            robot: A robot the server serves, for the kinematics-aware lift.
            frame: With a robot, the frame the poses are of.
            solver: With a robot, the IK's QP backend.
            interface: For a file that records none: a built-in interface's name.
            **params: Fields of :class:`~ifrecon.core.params.ReconstructionParams`
                (``epsilon`` [samples], ``delta`` [m] …).
        """
        options = {"robot": robot, "frame": frame, "solver": solver, "params": params or None}
        if interface is not None:
            if not isinstance(demo, str | Path):
                raise BadParameter("interface", interface, "only with a file: a "
                                   "Demonstration carries its interface")
            options["interface"] = interface
        answer = self._send("/v1/reconstruct", demo, options, True).json()
        return Reconstructed(demonstration(answer["demonstration"], source=self.url),
                             answer["reconstruction"], answer["feasibility"])

    def reconstruct_csv(self, demo: Demonstration | str | Path, **options: Any) -> bytes:
        """The lifted demonstration as the CSV ``ifrecon reconstruct`` writes (its bytes).

        Args:
            demo: As for :meth:`reconstruct`.
            **options: :meth:`reconstruct`'s keyword arguments.
        """
        params = {k: v for k, v in options.items()
                  if k not in ("robot", "frame", "solver", "interface")}
        given = {k: v for k, v in options.items() if k not in params}
        response = self._send("/v1/reconstruct", demo, given | {"params": params or None},
                              True, {"format": "csv"})
        out: bytes = response.content
        return out

    def submit_job(self, kind: str, path: str, *, robot: str | None = None,
                   **options: Any) -> str:
        """Start a job over a folder under the server's ``--data-dir``: the job's id.

        Args:
            kind: ``"check"``, ``"reconstruct"`` or ``"export"`` (as ``ifrecon export``:
                with ``format``, and optionally ``lift`` and ``task``).
            path: The folder (or a file), relative to the server's ``--data-dir``; with
                ``topics`` a ROS bag, with ``features`` a LeRobot dataset folder.
            robot: The robot (a check needs one; a reconstruct with one is kinematics-aware).
            **options: ``frame``, ``solver``, ``search``, ``self_collision``, ``table``,
                ``interface``, ``params`` (a dict of the lift's parameters), ``scene`` (an
                inline scene or a scene file's name in the folder); ``topics`` or
                ``features`` (a topic or feature map as a dict, what its TOML file holds);
                for export ``format``, ``lift``, ``task``.
        """
        body = {"kind": kind, "path": path, "robot": robot} | options
        job: str = self._call("POST", "/v1/jobs", json={k: v for k, v in body.items()
                                                        if v is not None}).json()["id"]
        return job

    def submit_archive(self, kind: str, archive: str | Path, *, robot: str | None = None,
                       **options: Any) -> str:
        """Start a job over a zip or tar archive of demonstration files or recordings: its id.

        The archive is uploaded and extracted by the server under its ``--data-dir`` (within
        its limits of size and members); the job is of its files, or of its one folder.
        With ``topics`` (``features``) it is of the ROS bags (LeRobot datasets) the archive
        holds, or is: each recording's episodes, one entry each.

        Args:
            kind: ``"check"``, ``"reconstruct"`` or ``"export"``.
            archive: A ``.zip``, ``.tar``, ``.tar.gz`` (``.tgz``), ``.tar.bz2`` or ``.tar.xz``
                file.
            robot: As :meth:`submit_job`.
            **options: As :meth:`submit_job` but ``params`` (give its fields, ``epsilon``,
                ``delta``, themselves); ``scene`` is a scene file's name in the archive or an
                inline scene (a dict), ``topics`` and ``features`` a map's TOML file in the
                archive or the map (a dict).

        Raises:
            BadParameter: not a zip or tar file by its name.
        """
        import json

        path = Path(archive)
        name = path.name.lower()
        media = next((m for suffixes, m in _ARCHIVES if name.endswith(suffixes)), None)
        if media is None:
            raise BadParameter("archive", str(archive), "a .zip, .tar, .tar.gz, .tgz, "
                               ".tar.bz2 or .tar.xz file")
        query = {"kind": kind, "robot": robot} | options
        for key in ("scene", "topics", "features"):
            if isinstance(query.get(key), dict):
                query[key] = json.dumps(query[key])
        params = {k: _query(v) for k, v in query.items() if v is not None}
        job: str = self._call("POST", "/v1/jobs", params=params, content=path.read_bytes(),
                              headers={"Content-Type": media}).json()["id"]
        return job

    def view(self, result_id: str, robot: str | None = None) -> str:
        """A job's result on the arm: the HTML page ``ifrecon view --html`` makes of it.

        Args:
            result_id: The result's id, as :meth:`results` gives it (``JOB-K``).
            robot: The arm, when the job named none (a paper lift); a job is viewed on its
                own robot.
        """
        params = {} if robot is None else {"robot": robot}
        page: str = self._call("GET", f"/v1/results/{result_id}/view", params=params).text
        return page

    def job(self, job_id: str) -> dict[str, Any]:
        """A job's status and progress (``done``, ``failed``, ``total`` files)."""
        out: dict[str, Any] = self._call("GET", f"/v1/jobs/{job_id}").json()
        return out

    def jobs(self) -> list[dict[str, Any]]:
        """Every job's status and progress, the newest first."""
        out: list[dict[str, Any]] = self._call("GET", "/v1/jobs").json()["jobs"]
        return out

    def results(self, job_id: str) -> list[dict[str, Any]]:
        """Each file of a job: its status, result (the report) and output file."""
        out: list[dict[str, Any]] = self._call("GET", f"/v1/jobs/{job_id}/results").json()[
            "results"]
        return out

    def cancel(self, job_id: str) -> dict[str, Any]:
        """Cancel a queued or running job: its state after."""
        out: dict[str, Any] = self._call("DELETE", f"/v1/jobs/{job_id}").json()
        return out

    def wait(self, job_id: str, timeout: float = 3600.0, poll: float = 0.2) -> dict[str, Any]:
        """The job's state once it has finished (done, failed, cancelled or interrupted).

        Args:
            job_id: The job.
            timeout: The longest to wait [s].
            poll: Time between two looks [s].

        Raises:
            ServiceTimedOut: it had not finished after ``timeout``.
        """
        end = time.monotonic() + timeout
        while True:
            state = self.job(job_id)
            if state["status"] in FINISHED:
                return state
            if time.monotonic() > end:
                raise ServiceTimedOut(None, f"job {job_id} is still {state['status']} after "
                                      f"{timeout:g} s")
            time.sleep(poll)


_ARCHIVES = (((".zip",), "application/zip"), ((".tar",), "application/x-tar"),
             ((".tar.gz", ".tgz"), "application/gzip"),
             ((".tar.bz2", ".tbz2", ".tbz"), "application/x-bzip2"),
             ((".tar.xz", ".txz"), "application/x-xz"))
"""An archive's file name endings, and the content type it is sent as."""


def _query(value: Any) -> str:
    """A query parameter's text: booleans as true/false, None as none."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return "none" if value is None else str(value)


__all__ = ["Client", "Reconstructed"]
