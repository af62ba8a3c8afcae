"""The cell side of :class:`~dmp_teach.sim.robot.SimRobot`: geometry, poses, capabilities.

A mixin of ``SimRobot`` (it uses the robot's model, data, lock and scenario): where the cases
and the target hole are, the removable obstacle, start configurations (IK), tcp poses, site
positions, and the optional robot capabilities of :mod:`dmp_teach.robot` that need only the
cell (tool kinematics, the storyboard). The capabilities that hand the whole robot to another
part (the virtual operator, the snapshot) are :class:`SimRobot`'s own methods.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from os import PathLike
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.robot import StoryboardFrame
from dmp_teach.sim import render
from dmp_teach.sim.checks import GeomRoles
from dmp_teach.sim.kinematics import DOWN_QUAT, Kinematics
from dmp_teach.sim.poses import ToolPoses
from dmp_teach.sim.scenarios import Scenario
from dmp_teach.sim.spec import JOINT_NAMES

FloatArray = NDArray[np.float64]


class CellMixin:
    """Cell geometry and capabilities of :class:`~dmp_teach.sim.robot.SimRobot`."""

    model: mujoco.MjModel
    data: mujoco.MjData
    kin: Kinematics
    scenario: Scenario
    roles: GeomRoles
    _lock: threading.RLock
    _n: int
    _tcp: int
    _entry: int
    _obstacle_present: bool
    _hand: object
    _site_ids: dict[str, int]

    def _init_obstacle(self) -> None:
        """The scenario's removable obstacle (its collision and visual geoms), if it has one."""
        removable = self.scenario.obstacle
        fixture = removable is not None and removable.startswith("fixture_")
        prefix = removable if fixture else f"obstacle_{removable}"
        body = removable if fixture else f"button_{removable}"
        self._obstacle_geoms = np.array(
            [
                i
                for i, n in enumerate(self.roles.names)
                if removable is not None and n.startswith(str(prefix))
            ],
            dtype=int,
        )
        self._obstacle_contype = self.model.geom_contype[self._obstacle_geoms].copy()
        self._obstacle_conaffinity = self.model.geom_conaffinity[self._obstacle_geoms].copy()
        self._obstacle_visual = np.array(
            [
                i
                for i in range(self.model.ngeom)
                if removable is not None and self.model.geom_bodyid[i] == self._body_id(str(body))
            ],
            dtype=int,
        )
        self._obstacle_visual_rgba = self.model.geom_rgba[self._obstacle_visual].copy()

    def _body_id(self, name: str) -> int:
        try:
            return int(self.model.body(name).id)
        except KeyError:
            return -2

    @property
    def obstacle_present(self) -> bool:
        """Scenario B: whether the button in the middle case is there (default True)."""
        return self._obstacle_present

    @obstacle_present.setter
    def obstacle_present(self, present: bool) -> None:
        with self._lock:
            self._obstacle_present = bool(present)
            if self._obstacle_geoms.size:
                on = 1 if present else 0
                self.model.geom_contype[self._obstacle_geoms] = self._obstacle_contype * on
                self.model.geom_conaffinity[self._obstacle_geoms] = self._obstacle_conaffinity * on
                for i, g in enumerate(self._obstacle_visual):
                    rgba = self._obstacle_visual_rgba[i].copy()
                    rgba[3] = rgba[3] if present else 0.0
                    self.model.geom_rgba[g] = rgba

    def start_configuration(self, offset: FloatArray | None = None) -> FloatArray:
        """Joints (7,) with the peg tip at the scenario's start (+ ``offset`` (3,) m), peg down."""
        tip = self.scenario.start_tip + (0 if offset is None else np.asarray(offset, float))
        return self.ik_tip(tip)

    def ik_tip(self, tip: FloatArray, quat: FloatArray = DOWN_QUAT) -> FloatArray:
        """Joints (7,) putting the peg tip at ``tip`` (3,) with tcp orientation ``quat`` (4,)."""
        q_n = self.scenario.q_nominal
        return self.kin.ik(np.asarray(tip, float), quat, q_n, q_n, site="peg_tip")

    def tcp_pose(self, q: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """tcp position (3,) and quaternion (4,), now or at joints ``q``."""
        if q is None:
            pos = self.data.site_xpos[self._tcp].copy()
            mat = self.data.site_xmat[self._tcp]
        else:
            pos, m3 = self.kin.site_pose(q, "tcp")
            mat = m3.ravel()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.asarray(mat, dtype=float))
        return pos, quat

    def site_positions(self, q: FloatArray, site: str = "peg_tip") -> FloatArray:
        """World positions (N, 3) of ``site`` along joint samples ``q`` (N, 7)."""
        return self.kin.positions(q, site)

    def site_position(self, site: str) -> FloatArray:
        """World position (3,) of ``site`` now (e.g. ``"peg_tip"``, ``"hole_entry_A"``)."""
        i = self._site_ids.get(site)
        if i is None:  # the id of a name once (the operator asks for the peg tip every tick)
            i = self._site_ids[site] = int(self.model.site(site).id)
        with self._lock:
            return self.data.site_xpos[i].copy()

    @property
    def hand_script(self) -> object:
        """The hand script leading the arm in lead-through now (e.g. the operator's
        :class:`~dmp_teach.sim.hand.HandPath`), or ``None`` when the hand holds still."""
        with self._lock:
            return self._hand

    @property
    def hole_entry(self) -> FloatArray:
        """Target hole entry (3,) in the world frame."""
        return self.data.site_xpos[self._entry].copy()

    def geom_box(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Centre (3,) and half-sizes (3,) of the axis-aligned box geom ``name`` (world, m):
        what a person sees of a fixture standing in the cell."""
        g = self.model.geom(name)
        return self.data.geom_xpos[g.id].copy(), np.asarray(g.size, dtype=float).copy()

    def shift_target(self, offset: FloatArray) -> None:
        """Move the target case (and its hole) by ``offset`` (3,) m: a calibration error after
        teaching. Its geoms and sites follow at the next forward pass."""
        with self._lock:
            body = int(self.model.site_bodyid[self._entry])
            self.model.body_pos[body] += np.asarray(offset, dtype=float)
            mujoco.mj_forward(self.model, self.data)

    def case_positions(self) -> dict[str, FloatArray]:
        """Hole entries (3,) of every case in the cell, by case name."""
        out = {}
        for i in range(self.model.nsite):
            name = self.model.site(i).name
            if name.startswith("hole_entry_"):
                out[name.removeprefix("hole_entry_")] = self.data.site_xpos[i].copy()
        return out

    def tool_kinematics(self) -> Kinematics:
        """Forward kinematics on its own scratch data (:class:`~dmp_teach.robot.SupportsToolPath`):
        ``positions(q)`` gives the peg tip (N, 3) along joint samples ``q`` (N, 7)."""
        return _PegTip(self.model)

    def pose_kinematics(self) -> ToolPoses:
        """Tool poses of joint recordings and joints of pose references, on its own scratch
        data (:class:`~dmp_teach.robot.SupportsPoseKinematics`; :mod:`dmp_teach.sim.poses`)."""
        return ToolPoses(self.model, JOINT_NAMES)

    def tool_target(self) -> FloatArray:
        """The target hole's entry (3,), world frame (m)."""
        return self.hole_entry

    def render_storyboard(
        self,
        frames: Sequence[StoryboardFrame],
        path: str | PathLike[str],
        *,
        camera: str = "overview",
        size: tuple[int, int] = (480, 360),
        title: str | None = None,
        columns: int = 2,
    ) -> Path:
        """Pose a private copy of the cell at each frame's joints, draw its tool paths, and
        write the panels as one PNG (:func:`dmp_teach.sim.render.storyboard`).

        The robot itself is not touched (its own ``data`` is not used).
        """
        cam = render.Camera(self.model, *size)
        data = mujoco.MjData(self.model)
        panels = []
        try:
            for caption, q, paths in frames:
                data.qpos[: self._n] = np.asarray(q, dtype=float)
                mujoco.mj_forward(self.model, data)
                panels.append((caption, cam.render(data, camera, list(paths))))
        finally:
            cam.close()
        return render.storyboard(panels, Path(path), title=title, columns=columns)


class _PegTip(Kinematics):
    """:class:`Kinematics` whose ``positions(q)`` follows the peg tip (a tool kinematics)."""

    def positions(self, q: FloatArray, site: str = "peg_tip") -> FloatArray:
        """World positions (N, 3) of ``site`` (default the peg tip) along ``q`` (N, 7)."""
        return super().positions(q, site)
