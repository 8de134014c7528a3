"""The ``gripdb`` console script: the domain's commands (:mod:`gripdb.cli`) and ``serve``, which
runs this HTTP service."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from gripdb import __version__
from gripdb import cli
from gripdb.commands import prepare_database, settings_for


def cmd_serve(args: Any) -> int:
    import uvicorn

    settings = settings_for(args)
    prepare_database(settings, precompute_example=True)
    from service.app import create_app     # imported here: the other commands need no web stack

    print(f"gripdb {__version__}: database {settings.resolved_database_url}")
    print(f"gripdb: API docs at http://{args.host}:{args.port}/docs")
    # one process only: each uvicorn worker process would start an embedded Dask cluster of its own
    uvicorn.run(create_app(settings), host=args.host, port=args.port, workers=1, log_level=args.log_level)
    return 0


def register(sub: Any) -> None:
    p: argparse.ArgumentParser = sub.add_parser("serve", help="migrate, seed an empty database, serve the API")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--log-level", default="info")
    p.add_argument("--data-dir", type=Path, default=None,
                   help="data directory (default $GRIPDB_DATA_DIR or ./gripdb-data)")
    p.set_defaults(func=cmd_serve)


def main(argv: list[str] | None = None) -> int:
    return cli.main(argv, extra_commands=[register])


if __name__ == "__main__":
    sys.exit(main())
