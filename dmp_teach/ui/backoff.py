"""The back-off key in a terminal: held ``b`` (or ``g`` forwards) moves the robot, its release
stops it and marks the separation there (issue 27; docs/tui.md, "Backing off").

A terminal sends no key-release events: a held key arrives as one press, then, after the
keyboard's auto-repeat delay (250-660 ms in the usual X11, Wayland, macOS and Windows
defaults), as repeated presses every 30-90 ms. So a hold is *a press followed by repeats*, and
the release is *no repeat for longer than the gap*: :data:`FIRST_GAP_S` after the first press
(longer than any usual repeat delay), :data:`REPEAT_GAP_S` once repeats have come (a few
repeat periods). A tap therefore backs off for :data:`FIRST_GAP_S` and stops; the release's
deceleration then takes about 0.35 s more (:mod:`dmp_teach.dmp.retrace`). ``space`` during a
back-off releases at once (the mark key: "stop here").
"""

from __future__ import annotations

from typing import Any

#: no repeat this long after the first press: released (s; above the usual auto-repeat delays)
FIRST_GAP_S = 0.75
#: no repeat this long after a repeat: released (s; a few auto-repeat periods)
REPEAT_GAP_S = 0.25


class BackOffHold:
    """Turns presses of the back-off keys into ``back_off`` and ``release_back_off``.

    Parameters
    ----------
    app : TeachApp
        Its ``set_timer``, ``fire`` and view; the session triggers go through its worker.
    """

    def __init__(self, app: Any) -> None:
        self.app = app
        self.direction: int | None = None
        self._timer: Any = None
        self.first_gap_s = FIRST_GAP_S
        self.repeat_gap_s = REPEAT_GAP_S

    @property
    def holding(self) -> bool:
        """A hold is running (its release not yet sent)."""
        return self.direction is not None

    def press(self, direction: int) -> None:
        """A press (first or repeated) of the key for ``direction`` (-1 back, +1 forward)."""
        if self.direction == direction:
            self._arm(self.repeat_gap_s)  # a repeat: the key is still held
            return
        if self.direction is not None:  # the other key while moving: release first
            self.release()
            return
        view = self.app.view
        if view is None or "back_off" not in view.valid:
            return
        self.direction = direction
        self.app.fire("back_off", direction=direction)
        self._arm(self.first_gap_s)

    def release(self) -> None:
        """The key is up (or space): stop smoothly, mark there."""
        if self._timer is not None:
            self._timer.stop()
            self._timer = None
        if self.direction is None:
            return
        self.direction = None
        self.app.release_back_off()

    def _arm(self, gap: float) -> None:
        if self._timer is not None:
            self._timer.stop()
        self._timer = self.app.set_timer(gap, self.release, name="back-off release")
