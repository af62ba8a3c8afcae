"""Contact force, jam and tilt checks of the realistic cell, against independent physics."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmp_teach.sim import SimRobot, contact


def test_jam_needs_force_duration_and_no_progress() -> None:
    rate, n = 250.0, 250
    still = np.zeros((n, 3))
    high = np.full(n, 30.0)
    assert contact.check_jam(high, still, rate)[0]
    # the same force while the tip slides 5 mm per second: progress, no jam
    sliding = np.column_stack([np.linspace(0, 0.005, n), np.zeros(n), np.zeros(n)])
    assert not contact.check_jam(high, sliding, rate)[0]
    # below the threshold, or above it for only 0.1 s: no jam
    assert not contact.check_jam(np.full(n, 19.0), still, rate)[0]
    short = np.zeros(n)
    short[100:125] = 50.0
    assert not contact.check_jam(short, still, rate)[0]
    long = np.zeros(n)
    long[100:160] = 50.0  # 0.24 s
    jammed, tick = contact.check_jam(long, still, rate)
    assert jammed and 150 <= tick < 160


def test_tilt_of_the_peg_axis() -> None:
    down = np.array([[0.0, 0.0, -1.0]])
    assert contact.tilt_deg(down)[0] == pytest.approx(0.0, abs=1e-9)
    a = np.radians(5.0)
    assert contact.tilt_deg(np.array([[np.sin(a), 0.0, -np.cos(a)]]))[0] == pytest.approx(5.0)


def test_contact_force_balances_a_known_push_on_the_resting_peg() -> None:
    # lead-through (no position servo, gravity compensated): only the contact holds a known
    # external push on the peg, so at rest the measured contact force equals it
    robot = SimRobot("A")
    e = robot.hole_entry
    q = robot.ik_tip(e + np.array([0.03, 0.0, 0.0005]))  # above the case top, beside the hole
    robot.reset(q)
    robot.start_lead_through()
    robot.data.eq_active[robot.model.equality("hand_weld").id] = 0  # nobody holds the arm
    peg = robot.model.body("peg").id
    push = np.array([0.0, 0.0, -8.0])
    for _ in range(500):
        robot.data.xfrc_applied[peg, :3] = push
        tip = robot.data.site_xpos[robot.model.site("peg_tip").id]
        robot.data.xfrc_applied[peg, 3:] = np.cross(tip - robot.data.xipos[peg], push)
        robot.advance(1 / 250)
    force = contact.arm_contact_force(robot.model, robot.data, robot.roles.arm)
    assert force == pytest.approx(8.0, rel=0.05)
    assert np.linalg.norm(robot.data.qvel[:7]) < 1e-2
    robot.data.xfrc_applied[:] = 0.0
    robot.stop_lead_through()


def test_no_contact_no_force() -> None:
    robot = SimRobot("A")
    mujoco.mj_forward(robot.model, robot.data)
    assert contact.arm_contact_force(robot.model, robot.data, robot.roles.arm) == 0.0
