"""Arguments shared by the subcommands: ``--profile`` (default: ``$DGNAV_PROFILE``, else quick)."""

from __future__ import annotations

import argparse

from dgnav.profiles import ENV_VAR, PROFILES, get_profile


def add_profile(parser: argparse.ArgumentParser) -> None:
    """``--profile`` on ``parser``; left out, :func:`resolve_profile` reads ``$DGNAV_PROFILE``."""
    parser.add_argument("--profile", choices=PROFILES, default=None, help=f"default: ${ENV_VAR} or quick")


def resolve_profile(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with a left-out ``--profile`` filled from ``$DGNAV_PROFILE`` (a ConfigError naming
    the variable when it holds no profile)."""
    if getattr(args, "profile", "") is None:
        args.profile = get_profile().name
    return args
