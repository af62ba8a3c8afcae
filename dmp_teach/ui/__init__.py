"""The operator TUI (Textual). Nothing in the core depends on this package.

``make_app(session, *, robot, operator=None, library, ...)`` builds the app from injected parts
(:mod:`dmp_teach.ui.app`); ``dmp-teach`` with no subcommand runs it on the simulated cell
(:mod:`dmp_teach.cli.tui`). Screens: :mod:`dmp_teach.ui.screens`; the braille plot widget:
:mod:`dmp_teach.ui.plot`; the session worker thread and its mailbox: :mod:`dmp_teach.ui.bridge`.
"""

from dmp_teach.ui.app import TeachApp, make_app

__all__ = ["TeachApp", "make_app"]
