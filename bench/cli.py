"""The ``wsplan`` command line (also ``python -m bench``).

Each layer contributes its own sub-commands through an ``add_commands(subparsers)`` function;
this module only assembles them and turns bad input into one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import os
import sys

from scenarios import ScenarioError

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Bad command-line input that argparse cannot see (e.g. an unknown planner name)."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (``wsplan bench: error: ...``) and exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="wsplan", description="Workspace-based motion planning and its benchmark.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=OneLineParser)
    import importlib

    for module in ("scenarios.cli", "wsplan.cli", "bench.plan_cmd", "bench.bench_cmd"):
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name == module:  # that layer has no commands yet
                continue
            raise
        mod.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ScenarioError, UsageError) as exc:
        print(f"wsplan: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("wsplan: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `wsplan ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
