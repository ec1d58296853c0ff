"""The simulated Robot Agent (§4.2.1, Fig 4-5): status, kinematics, motion, safety.

The motion control unit runs once per control period of the workcell. A pose
target is approached along a straight line with slerped orientation, the step
limited by the linear, angular and joint speed limits (§4.2.1: "interpolation is
necessary in order to keep the robot speeds and acceleration within predetermined
limits"); each step's joints come from the closed-form IK nearest to the last
command and pass the safety unit before they are commanded. A refused step halts
the arm where it is and keeps the reason. Only the holder of the exclusive control
right may command motion; ``stop`` halts within one control period and latches
until ``reset_stop``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from teachbot.hardware import a465
from teachbot.hardware import kinematics as kin
from teachbot.hardware.interfaces import (
    GripperState,
    MotionLimits,
    RobotStatus,
    Verdict,
)
from teachbot.hardware.safety import SafetyUnit, pose_problem
from teachbot.hardware.workcell import Workcell

_FLIP_JUMP = 0.35  # rad: a bigger jump of the nearest IK solution in one period is not a straight line
_ARM_FORCES = [800.0, 800.0, 500.0, 120.0, 120.0, 60.0]
#: The fingers' 5 mm foam pads are compliant: about 1 mm under the grip's ~10 N. As rigid boxes
#: they bear on a round object at two diagonal points only, about which a held bottle turns in
#: the fingers (and falls) while it is rolled to pour; compliant, the load spreads over the pad.
PAD_STIFFNESS = 1.0e4  # N/m
PAD_DAMPING = 100.0  # N s/m
#: Closing, each finger moves in at FINGER_CLOSING_SPEED with no more than TOUCH_FORCE (half a
#: foam block's weight), so the finger that touches first stops against the object instead of
#: pushing it across the table, which turned a standing block by up to 0.7 degrees before the
#: other finger arrived. Once both touch, each squeezes SQUEEZE_DEPTH beyond where it touched
#: with the grip force.
FINGER_CLOSING_SPEED = 0.045  # m/s
TOUCH_FORCE = 0.3  # N
SQUEEZE_DEPTH = 0.004  # m
TOUCH_TIMEOUT_S = 1.5  # a finger blocked short of anything it could touch squeezes after this


class SimulatedArm:
    """The A465 in a :class:`Workcell`, behind the :class:`~teachbot.hardware.interfaces.RobotArm` protocol."""

    def __init__(self, workcell: Workcell, limits: MotionLimits | None = None, safety: SafetyUnit | None = None,
                 grip_force: float = 20.0) -> None:
        self.workcell = workcell
        self.limits = limits or MotionLimits()
        self.safety = safety or SafetyUnit()
        self.grip_force = grip_force
        self._soften_pads()
        self._owner: str | None = None
        self._stopped = False
        self._gripper = GripperState.OPEN
        self._grip_targets: list[float] | None = None  # each finger's squeeze set point, once both touch
        self._closing_periods = 0
        self._target_pose: np.ndarray | None = None
        self._target_joints: np.ndarray | None = None
        self._goal_joints: np.ndarray | None = None  # safe IK solution of the pose target
        self._speed_scale = 1.0
        self.last_refusal = ""
        self.violations: list[str] = []  # safety rules broken by the simulated arm (must stay empty)
        self.max_joint_speed = 0.0  # fastest joint speed commanded so far, rad/s
        self.numerical_ik_calls = 0  # times the closed form had no safe solution and the fallback ran
        self.resync()
        workcell.add_controller(self._control)
        workcell.add_substep_hook(self._interpolate)
        workcell.add_load_hook(self.resync)

    def resync(self) -> None:
        """Take the arm's present joints as the command (after the scene was laid out)."""
        q = self.workcell.joint_positions()
        self._q_cmd = q.copy()
        self._q_prev = q.copy()
        self._substep = 0
        self._target_pose = None
        self._target_joints = None
        self._gripper = GripperState.OPEN

    # ------------------------------------------------------------------ status query

    def joints(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.workcell.joint_positions())

    def pose(self) -> tuple[float, ...]:
        return self.forward_kinematics(self.joints())

    def commanded_joints(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self._q_cmd)

    def commanded_pose(self) -> tuple[float, ...]:
        return self.forward_kinematics(self._q_cmd)

    @property
    def moving(self) -> bool:
        return self._target_pose is not None or self._target_joints is not None

    @property
    def gripper(self) -> GripperState:
        return self._gripper

    def status(self) -> RobotStatus:
        return RobotStatus(self.pose(), self.joints(), self._gripper, self.moving, self._stopped, self._owner,
                           self.workcell.time, self.last_refusal)

    # ------------------------------------------------------------------ kinematics

    def forward_kinematics(self, joints: Sequence[float]) -> tuple[float, ...]:
        return kin.forward_kinematics(joints)

    def inverse_kinematics(self, pose: Sequence[float], near: Sequence[float] | None = None) -> tuple[float, ...] | None:
        """Closed-form IK nearest to ``near`` (default: the present command) that the safety unit
        accepts; PyBullet's numerical solver only when the closed form has no such solution."""
        reference = self._q_cmd if near is None else near
        for solution in kin.inverse_kinematics_all(pose, reference):
            if self.safety.check(solution.joints):
                return solution.joints
        return self.numerical_inverse_kinematics(pose, reference)

    def numerical_inverse_kinematics(self, pose: Sequence[float], near: Sequence[float] | None = None) -> tuple[float, ...] | None:
        """The fallback: PyBullet's damped least-squares IK (joint damping 1e-3: with its default
        damping it misses by centimetres), accepted only when the result is within the joint
        limits, passes the safety unit and reaches ``pose`` within 0.1 mm and 0.05°. The solver
        starts from the arm's present joints (its ``currentPositions`` option shifts the answer
        in PyBullet 3.2.7), so ``near`` only picks between equivalent wrist angles."""
        self.numerical_ik_calls += 1
        wc, p = self.workcell, self.workcell.p
        target = np.asarray(pose, float)
        orientation = target[3:] / np.linalg.norm(target[3:])
        result = p.calculateInverseKinematics(
            wc.robot, wc.links["tcp"], list(target[:3]), list(orientation), jointDamping=[1e-3] * 8,
            maxNumIterations=500, residualThreshold=1e-10, physicsClientId=wc.client)
        reference = np.asarray(self._q_cmd if near is None else near, float)
        q = np.array([v + 2 * math.pi * round((r - v) / (2 * math.pi)) for v, r in zip(result[:6], reference)])
        dp, dr = kin.pose_error(kin.forward_kinematics(q), (*target[:3], *orientation))
        if dp >= 1e-4 or dr >= math.radians(0.05):
            return None
        joints = tuple(float(v) for v in q)
        if not kin.within_limits(joints) or not self.safety.check(joints):
            return None
        return joints

    def is_reachable(self, pose: Sequence[float]) -> Verdict:
        problem = pose_problem(pose)
        if problem is not None:
            return Verdict(False, problem)
        solutions = kin.inverse_kinematics_all(pose, self._q_cmd)
        if not solutions:
            if self.numerical_inverse_kinematics(pose) is not None:
                return Verdict(True)
            return Verdict(False, "the arm cannot reach that pose")
        verdict = Verdict(False, "")
        for solution in solutions:
            verdict = self.safety.check(solution.joints)
            if verdict:
                return verdict
        if self.numerical_inverse_kinematics(pose) is not None:
            return Verdict(True)
        return verdict

    # ------------------------------------------------------------------ control right

    def acquire(self, agent: str) -> bool:
        if self._owner in (None, agent):
            self._owner = agent
            return True
        return False

    def release(self, agent: str) -> None:
        if self._owner == agent:
            self._owner = None

    @property
    def controller(self) -> str | None:
        return self._owner

    def _may_command(self, agent: str) -> Verdict:
        if self._owner != agent:
            holder = self._owner or "nobody"
            return Verdict(False, f"{agent} does not hold the control right ({holder} does)")
        if self._stopped:
            return Verdict(False, "the emergency stop is on")
        return Verdict(True)

    def _refuse(self, verdict: Verdict) -> Verdict:
        self.last_refusal = verdict.reason
        return verdict

    # ------------------------------------------------------------------ motion commands

    def move_towards(self, agent: str, pose: Sequence[float], speed_scale: float = 1.0) -> Verdict:
        """Start (or retarget) a straight-line motion to ``pose``; refused commands are never executed."""
        for verdict in (self._may_command(agent), self.safety.check_speed(speed_scale)):
            if not verdict:
                return self._refuse(verdict)
        problem = pose_problem(pose)
        if problem is not None:
            return self._refuse(Verdict(False, problem))
        target = np.asarray(pose, float)
        target[3:] /= np.linalg.norm(target[3:])
        goal = self.inverse_kinematics(target)
        if goal is None:
            return self._refuse(self.is_reachable(target))
        self._goal_joints = np.asarray(goal)
        self._target_pose = target
        self._target_joints = None
        self._speed_scale = float(speed_scale)
        return Verdict(True)

    def move_joints(self, agent: str, joints: Sequence[float], speed_scale: float = 1.0) -> Verdict:
        """Joint-interpolated motion to ``joints`` (checked at the goal and on every step)."""
        for verdict in (self._may_command(agent), self.safety.check_speed(speed_scale), self.safety.check(joints)):
            if not verdict:
                return self._refuse(verdict)
        self._target_joints = np.asarray(joints, float)
        self._target_pose = None
        self._speed_scale = float(speed_scale)
        return Verdict(True)

    def move_joints_to(self, agent: str, joints: Sequence[float], speed_scale: float = 1.0, timeout: float = 30.0) -> Verdict:
        """``move_joints`` and advance simulated time until the motion ends."""
        return self._finish_motion(self.move_joints(agent, joints, speed_scale), timeout)

    def move_to(self, agent: str, pose: Sequence[float], speed_scale: float = 1.0, timeout: float = 30.0) -> Verdict:
        """``move_towards`` and advance simulated time until the motion ends."""
        return self._finish_motion(self.move_towards(agent, pose, speed_scale), timeout)

    def _finish_motion(self, verdict: Verdict, timeout: float) -> Verdict:
        """Advance simulated time until an accepted motion ends (or is refused on the way)."""
        if not verdict:
            return verdict
        self.last_refusal = ""
        self.wait_idle(timeout)
        if self.last_refusal:
            return Verdict(False, self.last_refusal)
        return Verdict(True) if not self.moving else Verdict(False, "the motion did not finish in time")

    def set_gripper(self, agent: str, state: GripperState) -> Verdict:
        verdict = self._may_command(agent)
        if not verdict:
            return self._refuse(verdict)
        self._gripper = state
        self._grip_targets = None
        self._closing_periods = 0
        p = self.workcell.p
        if state == GripperState.CLOSED:
            p.setJointMotorControlArray(self.workcell.robot, self.workcell.finger_joints, p.VELOCITY_CONTROL,
                                        targetVelocities=[FINGER_CLOSING_SPEED] * 2, forces=[TOUCH_FORCE] * 2,
                                        physicsClientId=self.workcell.client)
        else:
            self._drive_fingers_to([0.0, 0.0])
        return Verdict(True)

    def stop(self) -> None:
        """Emergency stop: hold the present joints from the next physics step on."""
        self._stopped = True
        self._target_pose = None
        self._target_joints = None
        q = self.workcell.joint_positions()
        self._q_cmd = q.copy()
        self._q_prev = q.copy()
        self._send(q, np.zeros(6))

    def reset_stop(self) -> None:
        self._stopped = False

    def halt(self) -> None:
        """End the present motion (not an emergency stop)."""
        self._target_pose = None
        self._target_joints = None

    # ------------------------------------------------------------------ simulated time

    def advance(self, seconds: float) -> None:
        self.workcell.advance(seconds)

    def wait_idle(self, timeout: float = 30.0) -> bool:
        end = self.workcell.time + timeout
        while self.moving and self.workcell.time < end:
            self.workcell.step_period()
        return not self.moving

    # ------------------------------------------------------------------ control loop

    def _control(self, _t: float) -> None:
        dt = self.workcell.control_period
        self._observe(dt)
        self._q_prev = self._q_cmd.copy()
        self._substep = 0
        self._grip()
        if self._stopped:
            return
        if self._target_pose is not None:
            q_next = self._pose_step(dt)
        elif self._target_joints is not None:
            q_next = self._joint_step(dt)
        else:
            return
        if q_next is None:
            return
        verdict = self.safety.check(q_next)
        if not verdict:
            self.last_refusal = verdict.reason
            self.halt()
            return
        speed = float(np.max(np.abs(q_next - self._q_cmd))) / dt
        self.max_joint_speed = max(self.max_joint_speed, speed)
        self._q_cmd = q_next

    def _pose_step(self, dt: float) -> np.ndarray | None:
        target = self._target_pose
        current = np.asarray(kin.forward_kinematics(self._q_cmd))
        dp = target[:3] - current[:3]
        r_now, r_goal = Rotation.from_quat(current[3:]), Rotation.from_quat(target[3:])
        angle = (r_now.inv() * r_goal).magnitude()
        distance = float(np.linalg.norm(dp))
        scale = self._speed_scale
        fraction = 1.0
        if distance > 1e-12:
            fraction = min(fraction, self.limits.linear_speed * scale * dt / distance)
        if angle > 1e-12:
            fraction = min(fraction, self.limits.angular_speed * scale * dt / angle)
        if fraction >= 1.0:
            step_pose = target
        else:
            rot = Slerp([0.0, 1.0], Rotation.concatenate([r_now, r_goal]))([fraction])[0]
            step_pose = np.r_[current[:3] + fraction * dp, rot.as_quat()]
        solutions = kin.inverse_kinematics_all(step_pose, self._q_cmd)
        jump = float(np.max(np.abs(np.asarray(solutions[0].joints) - self._q_cmd))) if solutions else math.inf
        if jump > _FLIP_JUMP:
            # The straight line passes a singularity, a joint limit or the edge of the reach:
            # go to the goal configuration in joint space instead (checked on every step).
            self._target_joints = self._goal_joints
            self._target_pose = None
            return self._joint_step(dt)
        q_next = np.asarray(solutions[0].joints)
        dq = q_next - self._q_cmd
        max_step = self.limits.joint_speed * scale * dt
        biggest = float(np.max(np.abs(dq)))
        if biggest > max_step:
            q_next = self._q_cmd + dq * (max_step / biggest)
        elif fraction >= 1.0:
            self._target_pose = None  # reached
        return q_next

    def _joint_step(self, dt: float) -> np.ndarray:
        dq = self._target_joints - self._q_cmd
        max_step = self.limits.joint_speed * self._speed_scale * dt
        biggest = float(np.max(np.abs(dq)))
        if biggest <= max_step:
            q_next = self._target_joints.copy()
            self._target_joints = None
            return q_next
        return self._q_cmd + dq * (max_step / biggest)

    def _soften_pads(self) -> None:
        cell = self.workcell
        for link in cell.finger_joints:
            cell.p.changeDynamics(cell.robot, link, contactStiffness=PAD_STIFFNESS, contactDamping=PAD_DAMPING,
                                  physicsClientId=cell.client)

    def _grip(self) -> None:
        """While closing, wait until both fingers touch something (or are fully closed); then
        squeeze each ``SQUEEZE_DEPTH`` beyond where it touched, with the same force on both
        sides, so a held object is neither pushed off centre nor let go. The motors keep that
        command until the gripper is set again."""
        if self._gripper != GripperState.CLOSED or self._grip_targets is not None:
            return
        cell = self.workcell
        self._closing_periods += 1
        fingers = cell.finger_positions()
        stopped = [x >= a465.FINGER_TRAVEL - 1e-4 or cell.finger_touches(link)
                   for link, x in zip(cell.finger_joints, fingers)]
        if not all(stopped) and self._closing_periods * cell.control_period < TOUCH_TIMEOUT_S:
            return
        self._grip_targets = [min(a465.FINGER_TRAVEL, float(x) + SQUEEZE_DEPTH) for x in fingers]
        self._drive_fingers_to(self._grip_targets)

    def _drive_fingers_to(self, targets: list[float]) -> None:
        """Each finger toward its target position, with at most the grip force."""
        p = self.workcell.p
        p.setJointMotorControlArray(self.workcell.robot, self.workcell.finger_joints, p.POSITION_CONTROL,
                                    targetPositions=targets, forces=[self.grip_force] * 2,
                                    targetVelocities=[0.0, 0.0], positionGains=[0.05, 0.05],
                                    physicsClientId=self.workcell.client)

    def _interpolate(self) -> None:
        n = self.workcell.config.substeps
        self._substep = min(self._substep + 1, n)
        alpha = self._substep / n
        q = self._q_prev + alpha * (self._q_cmd - self._q_prev)
        velocity = (self._q_cmd - self._q_prev) / self.workcell.control_period
        self._send(q, velocity)

    def _send(self, q: np.ndarray, velocity: np.ndarray) -> None:
        p = self.workcell.p
        p.setJointMotorControlArray(self.workcell.robot, self.workcell.arm_joints, p.POSITION_CONTROL,
                                    targetPositions=list(q), targetVelocities=list(velocity), forces=_ARM_FORCES,
                                    physicsClientId=self.workcell.client)

    def _observe(self, dt: float) -> None:
        """Check the simulated arm itself against the limits every period (test invariant)."""
        q = self.workcell.joint_positions()
        for v, (lo, hi) in zip(q, kin.JOINT_LIMITS):
            if not lo - 0.01 <= v <= hi + 0.01:
                self.violations.append(f"t={self.workcell.time:.2f}: joint beyond its limit ({math.degrees(v):.1f} deg)")
                break
