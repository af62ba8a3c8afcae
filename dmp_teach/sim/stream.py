"""The execution's control loop of :class:`~dmp_teach.sim.robot.SimRobot`: one 250 Hz tick
after another, the reference fed forward, the state and the contact force logged.

A mixin of ``SimRobot`` (like :mod:`dmp_teach.sim.cell` and :mod:`dmp_teach.sim.backoff`);
:meth:`StreamMixin._stream` is the hot loop of every execution (a study trial runs about 20,000
of its ticks), so the tick (:meth:`SimRobot._step_tick <dmp_teach.sim.robot.SimRobot>`: two
physics steps, the clock check, the stability guard every 25 ticks) is written out inside it,
the same operations in the same order.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.robot import JointState, TickCallback
from dmp_teach.sim import checks, contact
from dmp_teach.sim.control import Pacer, check_stable, raise_unstable

if TYPE_CHECKING:
    from dmp_teach.sim.checks import GeomRoles

FloatArray = NDArray[np.float64]


class StreamMixin:
    """The execution loop of :class:`~dmp_teach.sim.robot.SimRobot`."""

    model: mujoco.MjModel
    data: mujoco.MjData
    roles: GeomRoles
    realtime_factor: float | None
    _lock: threading.RLock
    _n: int
    _tcp: int
    _tip: int
    _vec: FloatArray
    _ff: FloatArray
    _sites: tuple[FloatArray, FloatArray]
    _tick_dt: float
    _steps: int
    _tick_count: int
    _viewer: Any
    _collisions: list[tuple[int, str, str]]

    if TYPE_CHECKING:  # SimRobot's own

        @property
        def time(self) -> float: ...

        def _set_ref(self, q: FloatArray, qd: FloatArray, qdd: FloatArray | None) -> None: ...

    def _stream(
        self,
        q_ref: FloatArray,
        qd_ref: FloatArray,
        qdd_ref: FloatArray,
        log: dict[str, FloatArray],
        *,
        stop: threading.Event | None,
        on_tick: TickCallback | None,
    ) -> int:
        """Stream the reference (then hold its end to settle), one control tick at a time,
        filling ``log`` (``q`` (N, 7), ``tip``/``tcp`` (N, 3), ``force`` (N,): the contact force
        on the arm (N), ``axis`` (N, 3): the peg's axis); returns the ticks done. A set
        ``stop`` ends it early, holding where the arm is."""
        n_ref, total, n = q_ref.shape[0], log["q"].shape[0], self._n
        meas, tip, tcp = log["q"], log["tip"], log["tcp"]
        force, axis = log["force"], log["axis"]
        zero = np.zeros(n)
        pacer = Pacer(self.realtime_factor, self.time)
        # the hot loop (one tick each): _set_ref inlined, the same operations in the same order
        model, data, lock, vec, ff = self.model, self.data, self._lock, self._vec, self._ff
        ctrl, qpos, qfrc, xpos, xmat = data.ctrl, data.qpos, data.qfrc_applied, *self._sites
        ref = np.hstack([q_ref, qd_ref])  # ctrl[:n] = q, ctrl[n:2n] = qd
        i_tip, i_tcp, arm, roles = self._tip, self._tcp, self.roles.arm, self.roles
        tick_dt, n_steps = self._tick_dt, self._steps
        done = 0
        for k in range(total):
            if stop is not None and stop.is_set():
                break
            with lock:
                if k < n_ref:
                    ctrl[: 2 * n] = ref[k]
                    vec[:n] = qdd_ref[k]
                    mujoco.mj_mulM(model, data, ff, vec)
                    qfrc[:n] = ff[:n]
                else:
                    self._set_ref(q_ref[-1], zero, None)
                expected = data.time + tick_dt  # _step_tick, inlined (hot loop)
                mujoco.mj_step(model, data, nstep=n_steps)
                self._tick_count += 1
                if abs(data.time - expected) > 1e-6:
                    raise_unstable(data)
                if self._tick_count % 25 == 0:
                    check_stable(data)
                if self._viewer is not None:
                    self._viewer.tick()
                meas[k] = qpos[:n]
                tip[k] = xpos[i_tip]
                tcp[k] = xpos[i_tcp]
                axis[k] = xmat[i_tcp][2::3]  # the tcp frame's z axis (column 2 of 3x3)
                if data.ncon:
                    force[k] = contact.arm_contact_force(model, data, arm)
                    for a, b in checks.contacts(data, roles):
                        self._collisions.append((k, a, b))
                state = None
                if on_tick is not None:
                    state = JointState(float(data.time), meas[k].copy(), data.qvel[:n].copy())
            done = k + 1
            if on_tick is not None and state is not None:
                on_tick(state)
            if pacer.factor is not None:
                pacer.wait(self.time)
        with self._lock:
            check_stable(self.data)
            if done == 0:  # stopped before the first tick: the one sample is where the arm is
                meas[0], tip[0], tcp[0] = qpos[:n], xpos[i_tip], xpos[i_tcp]
                axis[0] = xmat[i_tcp][2::3]
            if done < total:  # stopped: hold where we are
                self._set_ref(self.data.qpos[: self._n].copy(), zero, None)
        return done
