"""Noticing what a real arm reports while nothing else happens (a reflex while idle, the user
stop, a lost connection).

The session view (:func:`~dmp_teach.ui.views.make_view`) carries the arm's status line and its
fault, but it is built only after a command or a session event: an arm that faults while the
operator reads would show it only at the next key. While a robot that reports itself is open
(``SupportsArmStatus`` or ``SupportsRecovery``, the Franka) the app polls it at
:data:`ARM_POLL_HZ`: when the session worker is idle, a probe reads the arm's status and fault
*in the worker thread* (the driver's calls may block until their timeout; the UI thread never
calls the robot) and the worker mails a fresh view only when they changed
(:meth:`~dmp_teach.ui.bridge.SessionBridge.refresh_if_changed`). The Franka driver reads the arm
at most every 0.5 s, so a fault shows within about 0.75 s. The simulation reports neither
capability and is not polled.
"""

from __future__ import annotations

from typing import Any

from dmp_teach.robot import SupportsArmStatus, SupportsRecovery

#: How often the app asks the session worker to look at the arm (Hz).
ARM_POLL_HZ = 4.0


def arm_probe(session: Any) -> tuple[str, str]:
    """What the arm reports now: its status line and its fault ("" when none)."""
    robot = session.robot
    status = robot.arm_status() if isinstance(robot, SupportsArmStatus) else ""
    fault = (robot.arm_fault() or "") if isinstance(robot, SupportsRecovery) else ""
    return status, fault


def watch_arm(app: Any) -> None:
    """Start the poll on ``app`` (a :class:`~dmp_teach.ui.app.TeachApp`) when its robot
    reports itself."""
    if not isinstance(app.robot, (SupportsArmStatus, SupportsRecovery)):
        return

    def poll() -> None:
        if app.bridge.idle:  # never queue a probe behind a motion or another probe
            app.bridge.refresh_if_changed(arm_probe)

    app.set_interval(1.0 / ARM_POLL_HZ, poll, name="arm")
