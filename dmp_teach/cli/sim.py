"""`dmp-teach` subcommands: sim (being written; registers nothing yet)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add this module's subcommands to ``sub``."""
