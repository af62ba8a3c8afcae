"""``dmp-teach demo`` and ``dmp-teach experiment``: the teaching loop headless, in simulation.

* ``demo`` — one whole loop with the virtual operator, step by step (:mod:`dmp_teach.cli.demo`).
* ``experiment`` — the paper's experiment and its alternatives (:mod:`dmp_teach.cli.experiment`).

Both are registered here.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add ``demo`` (:mod:`dmp_teach.cli.demo`) and ``experiment``."""
    from dmp_teach.cli import demo, experiment
    from dmp_teach.robots.sim import scenario_names

    demo.add_parser(sub)
    experiment.add_parser(sub, scenario_names())
