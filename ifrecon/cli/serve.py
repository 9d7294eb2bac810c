"""``ifrecon serve``: the HTTP/JSON service, robot models kept warm (FastAPI on uvicorn)."""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path
from typing import Any

from ifrecon.cli.common import positive
from ifrecon.exceptions import BadInput, MissingDependency


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "serve", help="serve checks over HTTP/JSON, robot models kept warm",
        description="Run the ifrecon service (OpenAPI at /openapi.json, /docs): GET /healthz, "
        "/readyz, /v1/robots, /v1/interfaces; POST /v1/check, /v1/reconstruct; with "
        "--data-dir, /v1/jobs. It binds to loopback unless --host says otherwise, which then "
        "needs a token. Needs ifrecon[service].",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8321, help="port (default 8321)")
    p.add_argument("--workers", type=positive, default=None, metavar="N",
                   help="worker processes for the checks (default: every usable core)")
    token = p.add_mutually_exclusive_group()
    token.add_argument("--token", metavar="TOKEN",
                       help="bearer token every endpoint but /healthz needs")
    token.add_argument("--token-file", metavar="FILE", help="read the token from FILE")
    p.add_argument("--max-body-mb", type=positive, default=64, metavar="MB",
                   help="largest request body [MB] (default 64); larger ones are 413")
    p.add_argument("--time-limit", type=_seconds, default=300.0, metavar="S",
                   help="longest a request's work (or a job's file) may take [s] (default "
                   "300); one over it is 504 and its worker process is replaced")
    p.add_argument("--data-dir", metavar="DIR",
                   help="folder jobs (POST /v1/jobs) read from and write their outputs "
                   "under (DIR/jobs/ID/), with their state (DIR/jobs.sqlite3); without it "
                   "there are no jobs")
    p.add_argument("--max-extract-mb", type=positive, default=1024, metavar="MB",
                   help="most an uploaded dataset archive may hold once extracted [MB] "
                   "(default 1024); more is 413, naming the member")
    p.add_argument("--max-members", type=positive, default=10_000, metavar="N",
                   help="most files and folders an uploaded archive may hold (default "
                   "10000); more is 413")
    p.set_defaults(run=run)


def _seconds(text: str) -> float:
    """An argparse type: a positive, finite duration [s]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text} is not a positive finite duration [s]")
    return value


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    token = args.token
    if args.token_file:
        try:
            token = Path(args.token_file).read_text(encoding="utf-8").strip()
        except (OSError, ValueError) as err:
            raise BadInput(f"{args.token_file}: cannot be read ({err})") from None
        if not token:
            raise BadInput(f"{args.token_file}: is empty; expected the bearer token")
    if not _loopback(args.host) and not token:
        raise BadInput(f"--host {args.host}: serving beyond this machine needs a token "
                       "(--token or --token-file): without one anyone who can reach the port "
                       "could use it")
    if not 0 <= args.port <= 65535:
        raise BadInput(f"--port {args.port}: expected 0 … 65535")
    try:
        import uvicorn
    except ImportError as err:
        raise MissingDependency("ifrecon serve", "service") from err
    from ifrecon.core.parallel import usable_cores
    from ifrecon.service.app import create_app

    if args.data_dir is not None and not Path(args.data_dir).is_dir():
        raise BadInput(f"--data-dir {args.data_dir}: no such folder")
    app = create_app(token=token, workers=args.workers or usable_cores(),
                     max_body=args.max_body_mb * 1024 * 1024, time_limit=args.time_limit,
                     data_dir=args.data_dir, max_extract=args.max_extract_mb * 1024 * 1024,
                     max_members=args.max_members)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    return 0
