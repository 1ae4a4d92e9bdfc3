"""CLI: ``report`` (self-contained HTML/PDF report of a config) and ``serve`` (the local web app).

Both only parse, call the library and print (:mod:`swingdrive.report`, :mod:`swingdrive.web`).
"""

from __future__ import annotations

import socket
import sys

from swingdrive.cli.common import add_config_argument, positive_float, print_json
from swingdrive.constants import COMBINES, MODELS, TE_STEP_DEG
from swingdrive.exceptions import ConfigError

SERVE_HOST = "127.0.0.1"  # the app has no authentication: it listens on the loopback interface only


def cmd_report(args) -> int:
    """``swingdrive report``: a self-contained HTML report (with ``--pdf`` also a PDF) of a config.

    Exit 0; 2 on bad input.
    """
    from swingdrive.config import load_config
    from swingdrive.report import ReportOptions, build_report

    if not args.out.lower().endswith((".html", ".htm")):
        raise ConfigError(f"--out={args.out!r}: the report is an HTML file, give a name ending in .html")
    if args.samples is not None and args.samples < 1:
        raise ConfigError(f"--samples={args.samples}: must be an integer >= 1")
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed={args.seed}: must be an integer >= 0")
    from swingdrive.report.meta import report_meta_from_table

    step = positive_float(args.step_deg, "--step-deg", "deg")
    cfg = load_config(args.config)
    meta = report_meta_from_table(cfg.report).override(project=args.project, part=args.part, revision=args.revision,
                                                       author=args.author, date=args.date)
    opts = ReportOptions(model=args.model, combine=args.combine, tooth=args.tooth, step_deg=step, samples=args.samples,
                         seed=args.seed, meta=meta, front=args.front)
    result = build_report(cfg, args.out, recording=args.recording, pdf=args.pdf, options=opts)
    if args.json:
        print_json(result)
        return 0
    print(f"wrote {result['html']}" + (f" and {result['pdf']} ({result['pdf_pages']} pages)" if result["pdf"] else ""))
    for note in result["omitted"]:
        print(f"swingdrive: note: {note}", file=sys.stderr)
    return 0


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def serve_host(host: str, allow_remote: bool) -> str:
    """The address to listen on: the loopback interface unless ``--allow-remote`` is given.

    The app has no authentication and no TLS (docs/webapp.md): on another interface anyone who can
    reach the port can run studies on this machine. Another address therefore needs the explicit
    flag, and a warning is printed.
    """
    host = (host or "").strip()
    if not host:
        raise ConfigError("--host='': give an address, e.g. 127.0.0.1 (the default)")
    try:
        socket.getaddrinfo(host, None)
    except (OSError, UnicodeError) as exc:
        raise ConfigError(f"--host={host!r}: not an address of this machine ({getattr(exc, 'strerror', None) or exc})") from None
    if host not in LOOPBACK and not allow_remote:
        raise ConfigError(f"--host={host!r}: the web app has no authentication; to listen on an address other "
                          f"than the loopback interface, add --allow-remote (and trust everyone who can reach it)")
    return host


def _check_port(port: int, host: str = SERVE_HOST) -> None:
    if not 1 <= port <= 65535:
        raise ConfigError(f"--port={port}: must be an integer from 1 to 65535")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ConfigError(f"--port={port}: cannot listen on {host}:{port} ({exc.strerror or exc}); "
                              f"is another server running? choose another --port") from None


def cmd_serve(args) -> int:
    """``swingdrive serve``: run the local web app until Ctrl-C.

    Exit 0; 2 on a bad host or port or missing web extras.
    """
    try:
        import uvicorn

        from swingdrive.web.app import create_app
    except ImportError as exc:
        raise ConfigError(f"serve needs the web extras (fastapi, uvicorn, python-multipart): {exc}") from None
    host = serve_host(args.host, args.allow_remote)
    _check_port(args.port, host)
    if host not in LOOPBACK:
        print(f"swingdrive: warning: listening on {host}:{args.port}, reachable from other machines; the app has "
              f"NO authentication: anyone who can reach this port can use it", file=sys.stderr)
    print(f"swingdrive web app on http://{host}:{args.port}/ (Ctrl-C to stop)", file=sys.stderr)
    uvicorn.run(create_app(), host=host, port=args.port, log_level="warning")
    return 0


def register(subparsers) -> None:
    """Add the ``report`` and ``serve`` commands to ``subparsers``."""
    p = subparsers.add_parser("report", help="write a self-contained HTML report (optionally PDF) of a config")
    add_config_argument(p)
    p.add_argument("--out", default="report.html", help="HTML file to write (default report.html)")
    p.add_argument("--pdf", action="store_true", help="also write a PDF next to it (same name, .pdf)")
    p.add_argument("--recording", default=None, help="rig recording (CSV, CSV.gz, Parquet) to compare with")
    p.add_argument("--front", default=None, metavar="DIR",
                   help="a `swingdrive optimize --out` folder (front.csv, design_NNN.toml): adds the Design exploration "
                        "section (Pareto plot, table of designs)")
    p.add_argument("--model", choices=MODELS, default="linear", help="TE model (default linear)")
    p.add_argument("--combine", choices=COMBINES, default="loaded", help="tooth combination (default loaded)")
    p.add_argument("--tooth", type=int, default=0, help="tooth followed with --combine single (default 0)")
    p.add_argument("--step-deg", default=f"{TE_STEP_DEG:g}", help=f"WG step of the TE curves [deg] (default {TE_STEP_DEG:g})")
    p.add_argument("--samples", type=int, default=None, help="Monte-Carlo assemblies (default 20000)")
    p.add_argument("--seed", type=int, default=None, help="seed of the Monte Carlo (default 0)")
    for name, what in (("project", "project"), ("part", "part (drive) name"), ("revision", "revision"),
                       ("author", "author"), ("date", "date (default today)")):
        p.add_argument(f"--{name}", default=None, help=f"title block: {what} (overrides [report].{name})")
    p.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    p.set_defaults(func=cmd_report)

    p = subparsers.add_parser("serve", help="run the local web app (127.0.0.1 unless --allow-remote)")
    p.add_argument("--port", type=int, default=8050, help="TCP port (default 8050)")
    p.add_argument("--host", default=SERVE_HOST, help="address to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host other than the loopback interface (the app has no authentication)")
    p.set_defaults(func=cmd_serve)
