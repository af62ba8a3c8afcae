"""franky-sim whose physics waits for the controller's answer to each state during a motion.

Run as ``python -m tests.robots.lockstep_sim --hostname 127.X.Y.Z`` (what
:func:`tests.robots.conftest.franky_sim_server` starts).

Why. franky-sim as published (``franky-sim -s mujoco``) steps its MuJoCo arm every 1 ms of wall
time and, when the client's command for a state is late, applies the previous command again.
On a starved test machine the client (franky's 1 kHz control loop in the test process) is late
by tens of milliseconds: measured beside four busy loops (2026-12-22, this 2-core VM), the arm's
clock jumped by up to 48 ms between two states the driver received, 2-17 times per motion. For
those steps the last torque of the joint impedance controller is held on a free-moving arm; on
the wrist (joint 7, the lightest link) a 1 N m torque held for 50 ms moves it by about 0.1 rad,
and the driver's deviation stop (0.1 rad) ended 2 of 6 suite runs beside two busy loops. A real
FR3 does not hold a stale torque like that: it stops the motion with
``communication_constraints_violation`` when commands go missing, and a real setup runs its
client on a real-time kernel so that it does not miss them. What the tests check is the driver
(its streaming, watchdogs, stops and recordings), so here the simulated arm never runs ahead of
its controller: while a motion runs, each 1 ms step waits until the command answering the last
state has arrived (the real-time controller a real cell has). Outside motions, until the
client's control loop has sent its first command of a motion (libfranka answers only once it
has seen the new motion's mode in a state), and when a client stops answering for
:data:`ANSWER_WAIT` s, it steps on wall time as before.

The arm's clock (``state.time``) then advances exactly 1 ms per answered state, whatever the
load; only the wall time a motion takes grows with the load.
"""

from __future__ import annotations

import argparse
import logging
import select
import time
from typing import Any

from franky_sim import FrankaRobotServer, SimulationServer
from franky_sim.mujoco_simulator import MujocoSimulator

#: Longest wait (s of wall time) for the controller's answer before the arm steps anyway, so
#: that a client that stopped answering (but is still connected) does not freeze the simulator.
ANSWER_WAIT = 0.5


class LockstepRobotServer(FrankaRobotServer):
    """A robot server that knows whether a motion runs and whether its last state was answered."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.in_motion = False
        self.unanswered = False  # a state was sent in the motion and no command came since
        self.controlled = False  # the client's control loop has answered in this motion
        self.sent = 0  # states sent
        self.motion_from = 0  # states sent when the motion started
        super().__init__(*args, **kwargs)

    def start_motion(self, *args: Any, **kwargs: Any) -> None:
        super().start_motion(*args, **kwargs)
        self.in_motion, self.unanswered, self.controlled = True, False, False
        self.motion_from = self.sent

    def stop_motion(self, *args: Any, **kwargs: Any) -> None:
        super().stop_motion(*args, **kwargs)
        self.in_motion = False

    def _reset_state(self) -> None:
        super()._reset_state()
        self.in_motion = self.unanswered = False

    def _handle_udp_command(self, command_data: bytes) -> None:
        self.unanswered = False
        self.controlled = self.in_motion
        super()._handle_udp_command(command_data)

    def send_state(self) -> None:
        super().send_state()
        self.sent += 1
        if self.in_motion and self.controlled and self.udp_connected:
            self.unanswered = True

    def wait_for_answer(self, wait: float) -> None:
        """Process commands until the last state is answered, the motion ends or ``wait`` s
        have passed (then say so on stdout: the failure report of a test shows it)."""
        sock = self._FrankaServer__udp_socket  # type: ignore[attr-defined]
        start = time.monotonic()
        while self.in_motion and self.unanswered:
            left = start + wait - time.monotonic()
            if sock is None:
                return
            if left <= 0:
                print(
                    f"lockstep: no answer to state {self.sent} "
                    f"({self.sent - self.motion_from} into the motion) for {wait:g} s; "
                    "stepped without it"
                )
                return
            select.select([sock], [], [], min(left, 0.01))
            self.process_commands()


class LockstepSimulationServer(SimulationServer):
    """:class:`SimulationServer` with :class:`LockstepRobotServer` robots."""

    def init(self) -> None:
        for robot in self.sim.robots:
            server = LockstepRobotServer(robot, self._remaining_hostname_candidates)
            server.init()
            self.robot_servers.append(server)
        self.sim.start()

    def run_once(self, realtime: bool | float = True) -> None:
        start = time.time()
        for server in self.robot_servers:
            server.process_commands()
            assert isinstance(server, LockstepRobotServer)
            server.wait_for_answer(ANSWER_WAIT)
        self.sim.step()
        for server in self.robot_servers:
            server.send_state()
        time.sleep(max(0.0, 0.001 * float(realtime) - (time.time() - start)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hostname", required=True, help="loopback address to serve on")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s - %(levelname)s - %(message)s")
    logging.getLogger("numba").setLevel(logging.WARNING)
    with MujocoSimulator(enable_visualization=False) as sim:
        robot = sim.add_robot()
        with LockstepSimulationServer(sim, hostname_candidates=[args.hostname]) as server:
            print(f"Connect to the server using '{robot.hostname}' as the robot IP address")
            try:
                server.run_forever()
            except KeyboardInterrupt:
                print("\nShutting down server...")


if __name__ == "__main__":
    main()
