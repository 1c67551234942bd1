"""The ``dgnav`` command (``python -m dgnav.cli``): :mod:`.environment` and :mod:`.experiment` hold
the subcommands."""

from __future__ import annotations

import argparse
import sys

from dgnav.cli import environment, experiment
from dgnav.cli.arguments import resolve_profile
from dgnav.errors import DgnavError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dgnav", description="DGNav on procedurally generated houses")
    sub = parser.add_subparsers(dest="command", required=True)
    environment.add_commands(sub)
    experiment.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        resolve_profile(args).func(args)
    except DgnavError as exc:
        print(f"dgnav: error: {exc}", file=sys.stderr)
        return 1
    finally:
        distributed = sys.modules.get("dgnav.train.distributed")  # loaded by the commands torchrun may run
        if distributed is not None:
            distributed.teardown()
    return 0
