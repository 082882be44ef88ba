"""``wsplan arena DIR``: the real Planner Arena (the ``plannerarena`` package, extra ``arena``) on ``DIR/bench.db``.

Planner Arena is OMPL's Shiny app for benchmark databases; ``wsplan report`` builds
``DIR/bench.db`` from the OMPL logs (:mod:`bench.ompl_log`), progress included, so its
Progress tab draws quality over time.  The app reads its database from the ``DATABASE``
environment variable when it is imported, so the variable is set first.  It serves on
127.0.0.1 only (a benchmark folder is not for the network) until interrupted.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .cli import UsageError

DEFAULT_PORT = 8888  # Planner Arena's own default


def cmd_arena(args) -> int:
    from .ompl_log import DB_FILE

    db = Path(args.dir) / DB_FILE
    if not db.is_file():
        raise UsageError(f"{db}: no such file (build it with `wsplan report {args.dir}`)")
    os.environ["DATABASE"] = str(db.resolve())
    try:
        import shiny
        from plannerarena import app as arena
    except ImportError as exc:
        raise UsageError(f"Planner Arena is not installed ({exc.name} missing): pip install 'wsplan[arena]' "
                         "(or `pip install -e '.[arena]'` in a checkout)") from None
    print(f"wsplan arena: Planner Arena on {db} at http://127.0.0.1:{args.port}/ (Ctrl-C stops it)",
          file=sys.stderr, flush=True)
    shiny.run_app(arena.app, host="127.0.0.1", port=args.port)
    return 0


def _port(text: str) -> int:
    import argparse

    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"--port: expected a port number 1-65535, got {text!r}")
    return port


def add_commands(sub) -> None:
    a = sub.add_parser("arena", help="open a benchmark folder's bench.db in Planner Arena (needs the arena extra)",
                       description="Start OMPL's Planner Arena on DIR/bench.db, at http://127.0.0.1:PORT/.")
    a.add_argument("dir")
    a.add_argument("--port", type=_port, default=DEFAULT_PORT, help=f"port to serve on (default {DEFAULT_PORT})")
    a.set_defaults(func=cmd_arena)
