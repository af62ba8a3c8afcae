"""A small deterministic fake robot for workflow tests (tests only; the product uses the sim).

Three joints, 100 Hz. In lead-through the test "leads" it with :meth:`FakeRobot.lead`, which
appends samples of a given path to the recording. ``execute`` returns the reference itself as
the measured motion (perfect tracking, resampled at the control rate) and remembers that it
was commanded. The task succeeds when the executed motion ends within ``tolerance`` of
``target``.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import RobotError
from dmp_teach.robot import JointLimits, JointState, TaskResult, TickCallback

NAMES = ("j1", "j2", "j3")
RATE = 100.0
HOME = np.array([0.0, 0.2, -0.1])
TARGET = np.array([0.8, -0.3, 0.5])


def min_jerk(a: np.ndarray, b: np.ndarray, duration: float, rate: float = RATE) -> np.ndarray:
    """Minimum-jerk path from ``a`` to ``b``; shape ``(round(duration*rate)+1, n)``."""
    n = round(duration * rate) + 1
    s = np.linspace(0.0, 1.0, n)[:, None]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return a[None, :] + (b - a)[None, :] * blend


class FakeRobot:
    """A deterministic :class:`dmp_teach.robot.Robot` + ``SupportsTaskCheck`` for tests."""

    def __init__(self, target: np.ndarray = TARGET, tolerance: float = 0.02) -> None:
        self.target = np.asarray(target, float)
        self.tolerance = tolerance
        self.q = HOME.copy()
        self.t = 0.0
        self.executed: list[Trajectory] = []
        self.resets: list[np.ndarray | None] = []
        self.lead_through = False
        self._rec_t: list[float] = []
        self._rec_y: list[np.ndarray] = []
        self._last: Trajectory | None = None
        self.fail_execute: Exception | None = None

    # Robot protocol
    @property
    def name(self) -> str:
        return "fake-3dof"

    @property
    def cell(self) -> str:
        return "fake-cell"

    @property
    def joint_names(self) -> tuple[str, ...]:
        return NAMES

    @property
    def limits(self) -> JointLimits:
        return JointLimits(
            lower=np.array([-2.0, -2.0, -2.0]),
            upper=np.array([2.0, 2.0, 2.0]),
            velocity=np.array([3.0, 3.0, 3.0]),
        )

    @property
    def control_rate(self) -> float:
        return RATE

    def read_state(self) -> JointState:
        return JointState(self.t, self.q.copy(), np.zeros(3))

    def reset(self, q: np.ndarray | None = None) -> None:
        self.resets.append(None if q is None else np.array(q, float))
        self.q = HOME.copy() if q is None else np.array(q, float)

    def execute(
        self,
        reference: Trajectory,
        *,
        stop: threading.Event | None = None,
        on_tick: TickCallback | None = None,
    ) -> Trajectory:
        if self.lead_through:
            raise RobotError("cannot execute while in lead-through")
        if self.fail_execute is not None:
            raise self.fail_execute
        self.executed.append(reference)
        t = np.arange(0.0, reference.duration + 1e-9, 1.0 / RATE)
        y = np.stack(
            [np.interp(t, reference.t - reference.t[0], reference.y[:, j]) for j in range(3)],
            axis=1,
        )
        if on_tick is not None:
            for k in range(0, len(t), 10):
                on_tick(JointState(self.t + t[k], y[k], np.zeros(3)))
        self.t += float(t[-1]) + 1.0
        self.q = y[-1].copy()
        self._last = Trajectory(t + self.t, y, NAMES, "evaluation")
        return self._last

    def start_lead_through(self) -> None:
        if self.lead_through:
            raise RobotError("already in lead-through")
        self.lead_through = True
        self._rec_t = []
        self._rec_y = []

    def lead(self, path: np.ndarray) -> None:
        """Lead the arm along ``path`` (shape ``(n, 3)``), recording at the control rate."""
        assert self.lead_through, "lead() only in lead-through"
        for q in np.asarray(path, float):
            self.t += 1.0 / RATE
            self.q = q.copy()
            self._rec_t.append(self.t)
            self._rec_y.append(q.copy())

    def recording_sample(self) -> int:
        return len(self._rec_t) - 1

    def recording(self) -> Trajectory | None:
        if not self._rec_t:
            return None
        return Trajectory(np.array(self._rec_t), np.array(self._rec_y), NAMES, "demonstration")

    def stop_lead_through(self) -> Trajectory:
        if not self.lead_through:
            raise RobotError("not in lead-through")
        self.lead_through = False
        if not self._rec_t:
            return Trajectory(np.array([self.t]), self.q[None, :], NAMES, "demonstration")
        return Trajectory(np.array(self._rec_t), np.array(self._rec_y), NAMES, "demonstration")

    # SupportsTaskCheck
    def task_result(self) -> TaskResult:
        assert self._last is not None
        err = float(np.linalg.norm(self._last.y[-1] - self.target))
        ok = err <= self.tolerance
        return TaskResult(success=ok, summary=f"ended {err:.3f} rad from the target")


def deficient_demo() -> np.ndarray:
    """A demonstration that ends short of the target (the deficient one)."""
    short = HOME + 0.75 * (TARGET - HOME) + np.array([0.0, 0.15, 0.0])
    return min_jerk(HOME, short, 2.0)


def corrective_path(executed: Trajectory, back_fraction: float = 0.5) -> tuple[np.ndarray, int]:
    """Lead back along ``executed`` to ``back_fraction`` of it, then to the target.

    Returns the path and the mark sample (where the backward part ends).
    """
    y = executed.y
    k_back = int(len(y) * back_fraction)
    backward = y[::-1][: len(y) - k_back]
    forward = min_jerk(backward[-1], TARGET, 1.2)[1:]
    hold = np.repeat(TARGET[None, :], 30, axis=0)
    return np.vstack([backward, forward, hold]), len(backward) - 1


def marked_correction(session: Any, robot: FakeRobot) -> tuple[np.ndarray, int]:
    """From ``idle``: the deficient demonstration, its DMP evaluated and rejected, the arm led
    back to the middle of the executed motion and the separation marked there; returns the
    corrective path and the mark's sample in it (:func:`corrective_path`): the caller leads
    ``path[mark + 1 :]``, or part of it."""
    session.start_demonstration()
    robot.lead(deficient_demo())
    session.finish_demonstration()
    session.evaluate()
    session.reject()
    path, mark = corrective_path(session.evaluation, 0.5)
    robot.lead(path[: mark + 1])
    session.mark_separation()
    return path, mark


def rest(q: np.ndarray, seconds: float) -> np.ndarray:
    """``seconds`` of the arm held still at ``q``: shape ``(seconds * RATE, n)``."""
    return np.repeat(np.asarray(q, float)[None, :], round(seconds * RATE), axis=0)


def correct_with_rest(session: Any, robot: FakeRobot) -> int:
    """From ``ready``: evaluate, reject, lead back (after 1 s of rest) and mark, then the right
    ending with 4 s of rest after it, finish; returns the mark's sample."""
    session.evaluate()
    executed = session.evaluation
    assert executed is not None
    session.reject()
    # rest before leading back (kept: it is before the mark and is discarded anyway)
    back = executed.y[::-1][: len(executed.y) // 2]
    robot.lead(np.vstack([rest(executed.y[-1], 1.0), back]))
    mark = int(session.mark_separation())
    robot.lead(np.vstack([min_jerk(back[-1], TARGET, 1.2)[1:], rest(TARGET, 4.0)]))
    session.finish_correction()
    assert session.state == "ready"
    return mark
