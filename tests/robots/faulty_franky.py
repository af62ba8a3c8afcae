"""A fault-injecting layer at the franky API boundary (tests only).

:class:`FaultyFranky` wraps a franky module -- the real ``franky`` talking to franky-sim, or the
stand-in :mod:`tests.robots.fake_franky` -- and is handed to the Franka driver in its place
(``FrankaRobot(host, franky_module=FaultyFranky(franky))``). Everything the driver calls goes to
the wrapped module and its ``Robot``, except for the faults franky-sim cannot make, which are
injected the way libfranka 0.15 / franky 2.0 report them, with franky's own exception types:

* a reflex mid-motion (``reflex_after`` states into a motion): the motion is stopped, the robot
  mode reads ``Reflex`` with ``joint_reflex`` in the current and last-motion errors, and the
  motion's error is ``franky.ControlException('libfranka: Move command aborted: motion aborted
  by reflex! ["joint_reflex"]')``; motions are then rejected
  (``franky.CommandException('libfranka: Move command rejected: command not possible in the
  current mode ("Reflex")!')``) until ``recover_from_errors``;
* the user stop pressed mid-motion (``user_stop_after``): the motion is stopped, the mode reads
  ``UserStopped`` until :meth:`FaultyRobot.release_user_stop`, the motion's error is
  ``franky.CommandException('libfranka: Move command aborted: User Stop pressed!')``;
* the connection lost mid-motion (``lose_after``): no more states reach the motion's callbacks,
  and ``state``, ``poll_motion``, ``join_motion``, ``move`` and every command raise
  ``franky.NetworkException('libfranka: UDP receive: Timeout')`` (the wrapped arm's motion is
  still stopped when the driver asks, so that franky-sim ends up at rest);
* a motion that cannot start (``refuse_moves``: exceptions ``move`` raises, one per call, e.g.
  ``franky.InvalidOperationException`` as libfranka raises it while another control loop runs);
* a fault while idle: :meth:`FaultyRobot.inject_reflex` (the mode reads ``Reflex`` at once).

The injected mode and errors belong to the arm (:class:`ArmFaults`, shared by every connection
the module makes: a reflex is still there when the driver reconnects); a lost connection
belongs to its connection (reconnecting gives a working one, as after a cable was plugged in
again).

``set_guiding_mode`` is recorded (``guiding_calls``) and not passed on: franky-sim 1.0.4's server
exits on it. Faults are counted in the states the driver's callbacks received, so they happen at
a point of the motion whatever the machine's load.
"""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import franky

REFLEX = franky.ControlException(
    'libfranka: Move command aborted: motion aborted by reflex! ["joint_reflex"]'
)
USER_STOP = franky.CommandException("libfranka: Move command aborted: User Stop pressed!")
LOST = "libfranka: UDP receive: Timeout"
ANOTHER_LOOP = franky.InvalidOperationException(
    "libfranka robot: Cannot perform this operation while another control or motion loop is active."
)


@dataclass
class Faults:
    """What to inject; ``*_after`` count the states of the next motion (each fires once)."""

    reflex_after: int | None = None
    user_stop_after: int | None = None
    lose_after: int | None = None
    refuse_moves: list[BaseException] = field(default_factory=list)


class _Errors:
    """franky's ``Errors`` as the driver reads it (its ``str`` is ``[flag, ...]``)."""

    def __init__(self, names: list[str]) -> None:
        self.names = list(names)

    def __str__(self) -> str:
        return "[" + ", ".join(self.names) + "]"


class _State:
    """The wrapped arm's ``RobotState`` with the injected mode and errors."""

    def __init__(self, real: Any, robot: FaultyRobot) -> None:
        self._real, self._robot = real, robot

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    @property
    def robot_mode(self) -> Any:
        mode = self._robot.mode
        return self._real.robot_mode if mode is None else SimpleNamespace(name=mode)

    @property
    def current_errors(self) -> Any:
        return (
            self._real.current_errors if self._robot.mode is None else _Errors(self._robot.errors)
        )

    @property
    def last_motion_errors(self) -> Any:
        last = self._robot.last_motion_errors
        return self._real.last_motion_errors if last is None else _Errors(last)


@dataclass
class ArmFaults:
    """The injected condition of the arm itself: it outlives a connection (a reflex is still
    there when the driver reconnects)."""

    #: injected robot mode ("Reflex", "UserStopped") or None: the wrapped arm's own
    mode: str | None = None
    errors: list[str] = field(default_factory=list)
    last_motion_errors: list[str] | None = None
    recoveries: int = 0


class FaultyRobot:
    """The wrapped ``franky.Robot`` (see the module docstring)."""

    def __init__(self, real: Any, module: Any, faults: Faults, arm: ArmFaults) -> None:
        self._real, self._m, self.faults, self.arm = real, module, faults, arm
        self.lost = False
        self.guiding_calls: list[tuple[list[bool], bool]] = []
        self.states_in_motion = 0
        self._last_state_time = -1.0
        self._pending: BaseException | None = None
        self._lock = threading.Lock()

    def __getattr__(self, name: str) -> Any:
        if self._real is None:
            raise franky.NetworkException("libfranka: connection closed")
        return getattr(self._real, name)

    @property
    def mode(self) -> str | None:
        return self.arm.mode

    @property
    def errors(self) -> list[str]:
        return self.arm.errors

    @property
    def last_motion_errors(self) -> list[str] | None:
        return self.arm.last_motion_errors

    # -- faults ---------------------------------------------------------------------------
    def _on_motion_state(self, state: Any) -> bool:
        """Count a state of the running motion (each once, however many callbacks the motion
        has); False when it must not reach the driver."""
        t = float(state.time.to_sec())
        with self._lock:
            if t > self._last_state_time:
                self._last_state_time = t
                self.states_in_motion += 1
            return not self.lost and self.mode is None

    def _trip(self) -> None:
        """Fire the fault whose count of states has been reached (the driver's thread)."""
        f, n = self.faults, self.states_in_motion
        if f.lose_after is not None and n >= f.lose_after:
            f.lose_after = None
            self.lost = True
        for attr, mode, error in (
            ("reflex_after", "Reflex", REFLEX),
            ("user_stop_after", "UserStopped", USER_STOP),
        ):
            after = getattr(f, attr)
            if after is not None and n >= after and self.mode is None:
                setattr(f, attr, None)
                self._halt()
                with self._lock:
                    self.arm.mode = mode
                    self.arm.errors = ["joint_reflex"] if mode == "Reflex" else []
                    self.arm.last_motion_errors = ["joint_reflex"] if mode == "Reflex" else []
                    self._pending = error

    def _halt(self) -> None:
        """Stop the wrapped arm's motion (the arm's own reaction to the fault)."""
        try:
            self._real.stop()
            self._real.join_motion(timeout=2.0)
        except self._m.Exception:
            pass

    def _network(self) -> None:
        if self.lost:
            time.sleep(0.05)
            raise franky.NetworkException(LOST)

    def inject_reflex(self, errors: tuple[str, ...] = ("joint_reflex",)) -> None:
        """A reflex while idle (e.g. someone pushed the arm hard): the mode reads Reflex."""
        with self._lock:
            self.arm.mode, self.arm.errors, self.arm.last_motion_errors = "Reflex", list(errors), []

    def release_user_stop(self) -> None:
        """The operator released the user stop: the mode reads the arm's own again."""
        with self._lock:
            if self.arm.mode == "UserStopped":
                self.arm.mode = None

    # -- the franky API the driver calls ----------------------------------------------------
    @property
    def state(self) -> Any:
        self._trip()
        self._network()
        return _State(self._real.state, self)

    def move(self, motion: Any, asynchronous: bool = False) -> None:
        self._network()
        if self.faults.refuse_moves:
            raise self.faults.refuse_moves.pop(0)
        if self.mode is not None:
            raise franky.CommandException(
                "libfranka: Move command rejected: command not possible in the current mode "
                f'("{self.mode}")!'
            )
        with self._lock:
            self.states_in_motion = 0
            self._pending = None
            self.arm.last_motion_errors = None
        self._real.move(motion, asynchronous=asynchronous)

    def poll_motion(self) -> Any:
        self._trip()
        self._network()
        if self._pending is not None:
            error, self._pending = self._pending, None
            raise error
        return self._real.poll_motion()

    @property
    def is_in_control(self) -> bool:
        self._trip()
        return bool(self._real.is_in_control)

    def join_motion(self, timeout: float | None = None) -> bool:
        self._trip()
        if self.lost:
            self._halt()
        self._network()
        if self._pending is not None:
            error, self._pending = self._pending, None
            raise error
        return bool(self._real.join_motion(timeout=timeout))

    def stop(self) -> None:
        self._real.stop()  # also when "lost": franky-sim must end up at rest

    def recover_from_errors(self) -> bool:
        self._network()
        if self.mode == "UserStopped":
            raise franky.CommandException(
                "libfranka: Automatic error recovery command rejected: User Stop pressed!"
            )
        result = bool(self._real.recover_from_errors())
        with self._lock:
            self.arm.recoveries += 1
            self.arm.mode, self.arm.errors, self._pending = None, [], None
        return result

    def set_guiding_mode(self, axes: list[bool], elbow: bool) -> None:
        self._network()
        self.guiding_calls.append((list(axes), bool(elbow)))


class FaultyFranky:
    """The module the driver gets: the wrapped module's names, its ``Robot`` wrapped, and its
    motions' callbacks routed through the current :class:`FaultyRobot`."""

    def __init__(self, module: Any, faults: Faults | None = None) -> None:
        self._m = module
        self.faults = faults if faults is not None else Faults()
        self.robots: list[FaultyRobot] = []
        self.arm = ArmFaults()
        self.closed = False
        self.JointImpedanceTrackingMotion = self._gated(module.JointImpedanceTrackingMotion)
        self.JointMotion = self._gated(module.JointMotion)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._m, name)

    def close(self) -> None:
        """Drop every wrapped connection (the arm serves one client; a franky ``Robot``
        disconnects when it is collected); the module connects no more after this.

        Why the latter: ``robots`` keeps every connection it made (tests read them), so one
        made after the close stayed open when its driver was closed -- and franky-sim, which
        serves one client, answered no later connection (the reflex test's move back went
        through a still-patched ``_import_franky``; every test after it could not connect).
        """
        self._drop()
        self.closed = True

    def _drop(self) -> None:
        for robot in self.robots:
            robot._real = None
        gc.collect()

    def Robot(self, host: str, realtime_config: Any = None) -> FaultyRobot:
        if self.closed:
            raise AssertionError(
                "this FaultyFranky was closed: connect through franky itself (a connection "
                "made here would stay open in its robots list)"
            )
        self._drop()  # the arm serves one client: an earlier connection is gone by now
        real = self._m.Robot(host, realtime_config=realtime_config)
        robot = FaultyRobot(real, self._m, self.faults, self.arm)
        self.robots.append(robot)
        return robot

    def _gated(self, motion_class: type) -> type:
        owner = self

        def register_callback(motion: Any, callback: Callable[..., Any]) -> None:
            def gate(*args: Any) -> None:
                robot = owner.robots[-1] if owner.robots else None
                if robot is None or robot._on_motion_state(args[0]):
                    callback(*args)

            motion_class.register_callback(motion, gate)

        return type(
            f"Faulty{motion_class.__name__}",
            (motion_class,),
            {"register_callback": register_callback},
        )
