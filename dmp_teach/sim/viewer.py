"""MuJoCo's passive viewer attached to a :class:`~dmp_teach.sim.robot.SimRobot`.

:meth:`SimRobot.open_viewer <dmp_teach.sim.robot.SimRobot.open_viewer>` opens the viewer on the
cell's own ``model``/``data``. Every control tick (always under the simulation's lock: the
realtime physics thread, ``execute``, ``advance``) calls :meth:`ViewerHandle.tick`, which calls
the viewer's ``sync()`` at most ``sync_hz`` times per wall-clock second. ``sync()`` copies the
state to the viewer and writes the mouse perturbation (Ctrl + right-drag: a spring pulling the
clicked link towards the mouse) into ``data.xfrc_applied``. When the viewer *leads*
(``lead=True``), the hand weld is off in lead-through, so that force moves the compliant arm and
the 250 Hz recording records it; outside lead-through the perturbation is cleared after each
sync (it never pushes an executing arm).
"""

from __future__ import annotations

import contextlib
import threading
import time as _time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import RenderingUnavailable, RobotError

#: how often (per wall-clock second) the physics hands its state to an open MuJoCo viewer
VIEWER_SYNC_HZ = 50.0


def viewer_module() -> Any:
    """``mujoco.viewer`` (a function, so that tests can hand in a fake without a display)."""
    import mujoco.viewer

    return mujoco.viewer


def display_problem() -> str | None:
    """``None`` when a window can be opened here, else why not (checked without crashing:
    MuJoCo's viewer ends the whole process when GLFW cannot open the display)."""
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    try:
        import warnings

        import glfw

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if not glfw.init():
                return f"GLFW cannot open the display {os.environ.get('DISPLAY', '')!r}"
    except Exception as exc:  # no GLFW library
        return f"GLFW is unavailable ({exc})"
    return None


class ViewerHandle:
    """MuJoCo's passive viewer attached to a :class:`SimRobot` (see :meth:`SimRobot.open_viewer`).

    It holds what it needs of the robot, no more: the cell's ``data`` (the perturbation is
    cleared there), the physics lock, whether the arm is in lead-through, and how to detach
    from the robot (``detach(view)``, called with the lock held).

    Attributes
    ----------
    leads : bool
        The viewer's mouse drag leads the arm in lead-through (the hand weld is off).
    sync_hz : float
        Most ``sync()`` calls per wall-clock second.
    n_syncs : int
        ``sync()`` calls so far.
    """

    def __init__(
        self,
        viewer: Any,
        *,
        data: mujoco.MjData,
        lock: threading.RLock,
        in_lead_through: Callable[[], bool],
        detach: Callable[[ViewerHandle], None],
        leads: bool,
        sync_hz: float,
        threads: tuple[threading.Thread, ...] = (),
    ) -> None:
        self.viewer = viewer
        self._data = data
        self._lock = lock
        self._in_lead_through = in_lead_through
        self._detach = detach
        self._threads = threads
        self.leads = leads
        self.sync_hz = float(sync_hz)
        self.n_syncs = 0
        self._period = 1.0 / self.sync_hz
        self._next = 0.0
        self._closed = False

    def is_running(self) -> bool:
        """Whether the window is open (the user may close it)."""
        if self._closed:
            return False
        try:
            return bool(self.viewer.is_running())
        except Exception:
            return False

    def tick(self) -> None:
        """Called by the physics every control tick (lock held): sync at most ``sync_hz``."""
        now = _time.perf_counter()
        if now >= self._next:
            self._next = now + self._period
            self.sync()

    def sync(self) -> None:
        """Hand the state to the viewer and take its perturbation (lock held)."""
        if not self.is_running():
            self._detach(self)
            return
        self.viewer.sync()
        self.n_syncs += 1
        if not self._in_lead_through():
            self._data.xfrc_applied[:] = 0.0

    def close(self) -> None:
        """Close the window and detach from the robot (idempotent, any thread)."""
        if self._closed:
            return
        self._closed = True
        with self._lock:
            self._detach(self)
        with contextlib.suppress(Exception):  # already closed by the user
            self.viewer.close()
        # let the viewer's render thread finish: a process that exits while it tears down its
        # window crashes (SIGSEGV, MuJoCo 4.0 + GLFW); it takes ~20 ms
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(5.0)

    def __enter__(self) -> ViewerHandle:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class ViewerMixin:
    """The viewer side of :class:`~dmp_teach.sim.robot.SimRobot` (the robot's model, data,
    lock, weld and hand).

    What it uses of the robot is declared here: the attributes below, and ``tcp_pose``
    (:class:`~dmp_teach.sim.cell.CellMixin`'s) for the hand to take over where the arm is.
    """

    tcp_pose: Callable[[], tuple[NDArray[np.float64], NDArray[np.float64]]]
    model: mujoco.MjModel
    data: mujoco.MjData
    _lock: threading.RLock
    _mode: str
    _weld: int
    _hand: Any
    _hand_pos: np.ndarray
    _hand_quat: np.ndarray
    _hand_mocap: int
    _viewer: ViewerHandle | None

    def open_viewer(
        self, *, lead: bool = True, sync_hz: float = VIEWER_SYNC_HZ, show_ui: bool = False
    ) -> ViewerHandle:
        """Open MuJoCo's passive viewer on this cell (needs a display).

        Parameters
        ----------
        lead : bool
            The person leads the arm in the viewer: in lead-through the hand weld is off and
            MuJoCo's mouse perturbation (double-click a link to select it, then Ctrl +
            right-drag to pull it; Ctrl + left-drag turns it) moves the compliant arm; the
            recording records it. ``False``: the viewer only shows the cell (the virtual
            operator or the keyboard lead).
        sync_hz : float
            Most viewer syncs per wall-clock second (made by the physics, lock held).
        show_ui : bool
            Show the viewer's side panels.

        Returns
        -------
        ViewerHandle
            ``close()`` closes the window; ``n_syncs``, ``is_running()``.

        Raises
        ------
        RenderingUnavailable
            No display here (neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``, or GLFW cannot open
            it), or MuJoCo's viewer is unavailable.
        RobotError
            A viewer is open already.
        """
        if not sync_hz > 0:
            raise RobotError(f"sync_hz must be positive, got {sync_hz}", param="sync_hz")
        if self._viewer is not None and self._viewer.is_running():
            raise RobotError("the MuJoCo viewer is open already; close it first")
        why = display_problem()
        if why is not None:
            raise RenderingUnavailable(
                f"the MuJoCo viewer needs a display ({why}); open it where there is one (X "
                "forwarding, or a virtual display: Xvfb), or do without it",
                param="viewer",
            )
        try:
            module = viewer_module()
        except Exception as exc:
            raise RenderingUnavailable(f"MuJoCo's viewer is unavailable: {exc}") from exc
        with self._lock:
            before = set(threading.enumerate())
            try:
                raw = module.launch_passive(
                    self.model, self.data, show_left_ui=show_ui, show_right_ui=show_ui
                )
            except Exception as exc:
                raise RenderingUnavailable(f"MuJoCo's viewer could not open: {exc}") from exc
            threads = tuple(  # the viewer's render thread (mujoco.viewer names it so)
                t for t in threading.enumerate() if t not in before and "_launch_internal" in t.name
            )
            view = ViewerHandle(
                raw,
                data=self.data,
                lock=self._lock,
                in_lead_through=lambda: self._mode == "lead",
                detach=self._viewer_gone,
                leads=bool(lead),
                sync_hz=sync_hz,
                threads=threads,
            )
            self._viewer = view
            if lead and self._mode == "lead":
                self.data.eq_active[self._weld] = 0
            view.sync()
        return view

    @property
    def viewer(self) -> ViewerHandle | None:
        """The open viewer, if any."""
        return self._viewer

    @property
    def viewer_leads(self) -> bool:
        """An open viewer leads the arm in lead-through (mouse drag instead of the hand)."""
        view = self._viewer
        return view is not None and view.leads

    def _viewer_gone(self, view: ViewerHandle) -> None:
        """Detach ``view`` (closed by the user or by ``close()``; lock held)."""
        if self._viewer is not view:
            return
        self._viewer = None
        self.data.xfrc_applied[:] = 0.0
        if self._mode == "lead" and view.leads:
            # the hand takes over where the arm is now, without a jump
            self._hand = None
            self._hand_pos, self._hand_quat = self.tcp_pose()
            self.data.mocap_pos[self._hand_mocap] = self._hand_pos
            self.data.mocap_quat[self._hand_mocap] = self._hand_quat
            self.data.eq_active[self._weld] = 1
