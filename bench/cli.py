"""The ``wsplan`` command line (also ``python -m bench``).

Each layer contributes its own sub-commands through an ``add_commands(subparsers)`` function;
this module only assembles them and turns bad input into one line on stderr and exit status 2.
Building the parser imports only the standard library (each command imports what it uses when
it runs), so ``wsplan --help`` and ``wsplan scenario check`` start fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Bad command-line input that argparse cannot see (e.g. an unknown planner name)."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (``wsplan bench: error: ...``) and exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class VersionAction(argparse.Action):
    """``--version``: the version string is computed (git is asked) only when it is asked for."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from .version import version_string

        print(f"{parser.prog} {version_string()}")
        parser.exit(0)


def is_bad_input(exc: BaseException) -> bool:
    """A :class:`UsageError`, or a ``ScenarioError`` (then ``scenarios.model`` is loaded already)."""
    model = sys.modules.get("scenarios.model")
    return isinstance(exc, UsageError) or (model is not None and isinstance(exc, model.ScenarioError))


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="wsplan", description="Workspace-based motion planning and its benchmark.")
    parser.add_argument("--version", action=VersionAction, help="print the version (and git commit) and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=OneLineParser)
    for module in ("scenarios.cli", "wsplan.figures.cli", "bench.plan_cmd", "bench.bench_cmd", "bench.arena_cmd"):
        importlib.import_module(module).add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("wsplan: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `wsplan ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:
        if not is_bad_input(exc):
            raise
        print(f"wsplan: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
