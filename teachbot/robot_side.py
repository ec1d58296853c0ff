"""The simulated robot as the dialogue uses it: made on first need, driven in simulated time.

Glue between the stages (which see only this small surface) and
:class:`teachbot.hardware.simulation.Simulation`. It also settles one ordering
detail of transcripts and of people: "teleoperation system follow me" may come
before the hand-pose stream starts (``@teleop``); following then begins with it.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

log = logging.getLogger("teachbot.robot")
RECOVERY_SUPPORT_N = 0.3  # N: the support carries the object (as the performer's guarded put-down)

DEFAULT_SCENE = "lay_out_table_demo"


@dataclass(frozen=True)
class _Accepted:
    """A verdict for a follow request that waits for its stream."""

    allowed: bool = True
    reason: str = ""

    def __bool__(self) -> bool:
        return self.allowed


def check_scene(scene: str):
    """The scene ``scene`` (a name or a ``teachbot-scene/1`` file), refused with a sentence naming the
    file and the key when it cannot be laid out safely — before anything in the workcell changes."""
    from teachbot.errors import TeachbotError
    from teachbot.hardware.safety import start_configuration
    from teachbot.hardware.scene import load_scene

    layout = load_scene(scene)
    joints, verdict = start_configuration(layout.robot_start)
    if joints is None:
        raise TeachbotError(f"{scene}: the key 'robot_start' is not a safe start pose for the arm "
                            f"({verdict.reason}).")
    return layout


class RobotSide:
    def __init__(self, scene: str | None = DEFAULT_SCENE, *, gui: bool = False, vision_noise: bool = True,
                 seed: int = 0, beads: int = 100) -> None:
        if scene is not None:
            check_scene(scene)
        self.scene = scene
        self.gui, self.vision_noise, self.seed, self.beads = gui, vision_noise, seed, beads
        self._sim = None
        self._follow_requested = False
        self._resume = False
        self._jog = None  # keyboard jogging source (REPL), see enable_jogging
        self._pad = None  # a gamepad's reader (hardware.gamepad), moving the keyboard's hand too
        self._jog_followed = None  # what "follow me" follows while jogging: the keys, or keys and pad
        self.gamepad_note = ""  # one line: which gamepad moves the hand too, or why none does
        self._udp = None  # an external tracker's UDP stream, see enable_udp
        self._clock: threading.Thread | None = None
        self._clock_stop = threading.Event()
        self._performer = None  # the Task-Performing Agent, made when a learned task first runs
        self._taught: dict | None = None  # ground-truth poses at the end of the last demonstration (@expect)

    # ------------------------------------------------------------------ lifecycle
    @property
    def sim(self):
        if self._sim is None:
            from teachbot.hardware.simulation import Simulation

            self._sim = Simulation.start(self.scene, gui=self.gui, beads=self.beads,
                                         vision_noise=self.vision_noise, seed=self.seed)
        return self._sim

    @property
    def started(self) -> bool:
        return self._sim is not None

    def set_scene(self, scene: str) -> None:
        """``@scene``: lay out another workcell (validated now, loaded when the simulator runs)."""
        check_scene(scene)  # a clear error for an unknown name or a broken file, before anything changes
        self.scene = scene
        if self._sim is not None:
            self._sim.load(scene)

    def set_vision_noise(self, on: bool) -> None:
        self.vision_noise = on
        if self._sim is not None:
            self._sim.set_vision_noise(on)

    # ------------------------------------------------------------------ interactive use (REPL)
    def enable_jogging(self) -> None:
        """"follow me" without a hand-pose stream follows the keyboard (``jog``) instead."""
        from teachbot.hardware.sources import JogSource

        self._jog = JogSource()

    def enable_gamepad(self, reader) -> None:
        """A pad (``hardware.gamepad.PadReader``) moves the keyboard's virtual hand too while following."""
        self._pad = reader

    def enable_udp(self, port: int, host: str = "127.0.0.1"):
        """"follow me" follows JSON hand poses arriving on ``host:port`` (loopback unless told otherwise)."""
        from teachbot.hardware.sources import UdpSource

        self._udp = UdpSource(port, host)
        return self._udp.address

    @property
    def jogging(self) -> bool:
        return (self._jog is not None and self._sim is not None and self._sim.teleop.following
                and self._sim.teleop.source is self._jog_followed)

    def jog(self, key: str) -> bool:
        return self._jog.press(key) if self.jogging else False

    def exploration_progress(self) -> tuple[int, int] | None:
        """(views done, views on the route) while an exploration moves, None otherwise (no lock needed)."""
        return self._sim.vision.progress if self._sim is not None else None

    def checking_path(self) -> bool:
        """True while a task path is examined for reach before a run (no lock needed)."""
        return self._performer is not None and self._performer.checking

    def run_progress(self):
        """How far a run of a learned task is (``RunProgress``), None when none runs (no lock needed)."""
        return self._performer.progress() if self._performer is not None else None

    @property
    def jog_source(self):
        """The keyboard's virtual hand (its step size and gripper request), None without jogging."""
        return self._jog

    def run_in_real_time(self, lock: threading.Lock, on_failure: Callable[[str], None] | None = None) -> None:
        """Advance the simulation with the wall clock in a background thread (the REPL; replays don't).

        A control period that fails stops the robot (never a silent death of the clock): the teacher
        is told once through ``on_failure``, and the clock goes on; if the simulation keeps failing,
        the clock stops and says so."""
        report = on_failure or (lambda message: None)

        def tick() -> None:
            next_tick = time.monotonic()
            failures = 0
            while not self._clock_stop.is_set():
                period = 0.05
                # The lock is waited for in short spells: whoever closes the robot may hold it (the REPL's
                # exit does), and the clock must see the stop without waiting for that turn to end.
                if not lock.acquire(timeout=0.1):
                    continue
                try:
                    sim = self._sim  # read under the lock: close() clears it
                    if self._clock_stop.is_set():
                        return
                    if sim is not None:
                        try:
                            period = sim.workcell.control_period
                            sim.workcell.step_period()
                            failures = 0
                        except Exception as exc:
                            failures += 1
                            if not self._clock_failed(exc, failures, report):
                                return
                finally:
                    lock.release()
                next_tick += period
                delay = next_tick - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_tick = time.monotonic()  # fell behind (e.g. an exploration): do not race to catch up

        self._clock = threading.Thread(target=tick, name="teachbot-sim-clock", daemon=True)
        self._clock.start()

    MAX_CLOCK_FAILURES = 50  # control periods in a row (one second) before the clock gives up

    def _clock_failed(self, exc: Exception, failures: int, report: Callable[[str], None]) -> bool:
        """A failed control period: stop the robot, tell the teacher once; False when the clock must stop."""
        from teachbot.errors import describe

        if failures == 1:
            log.exception("a control period of the simulation failed")
            try:
                self.stop()
            except Exception:  # the arm could not even be told to stop: the clock stops below
                log.exception("the robot could not be stopped after a failed control period")
                failures = self.MAX_CLOCK_FAILURES
            report(f"I stopped the robot because its simulation failed ({describe(exc).rstrip('.')}). "
                   "Say what you want to do next.")
        if failures >= self.MAX_CLOCK_FAILURES:
            report("The simulation keeps failing, so the robot stays still. Please leave (Ctrl-D) and start "
                   "teachbot again; everything you confirmed is saved.")
            return False
        return True

    def close(self) -> None:
        if self._udp is not None:
            self._udp.close()
        self._clock_stop.set()
        if self._clock is not None:
            self._clock.join(timeout=2.0)
        if self._sim is not None:
            self._sim.close()
            self._sim = None

    # ------------------------------------------------------------------ vision
    def explore(self, known: dict[str, list[dict]]):
        """"it is ready": the exploration route, then the objects found are handed to teleoperation."""
        if self.sim.teleop.following:
            self.sim.teleop.stop_following()
        self.sim.arm.reset_stop()  # "it is ready" is a new, explicit command after an emergency stop
        report = self.sim.vision.explore(known)
        table = self.sim.vision.config.min_table_area  # the platform under them gets no frame
        self.sim.workcell.window.show_objects([o for o in report.objects if o.features.area < table])  # --gui
        self.sim.teleop.set_objects(report.objects)
        self.performer.set_objects(report.objects)
        return report

    def object_under_gripper(self, known: dict[str, list[dict]]):
        return self.sim.vision.object_under_gripper(known)

    @staticmethod
    def features_of(detected: Any) -> dict:
        return detected.features.to_dict()

    # ------------------------------------------------------------------ teleoperation
    @property
    def teleoperation(self):
        return self.sim.teleop

    def follow(self, resume: bool = False):
        teleop = self.sim.teleop
        self.sim.arm.reset_stop()  # a new, explicit command after an emergency stop
        if self._udp is not None:
            self._udp.malformed = 0  # counted per following, and told when it stops
            verdict = teleop.follow(self._udp, resume=resume)
            if not verdict and self._udp.received == 0:
                return _Accepted(False, f"no hand pose has arrived on UDP port {self._udp.address[1]} yet")
            return verdict
        if self._jog is not None:
            from teachbot.hardware.sources import JogSource

            # the virtual hand starts where the arm is; the step size chosen (fine or coarse) stays
            self._jog = JogSource(step=self._jog.step, angle_step=self._jog.angle_step)
            self._jog_followed = self._jog
            if self._pad is not None:
                from teachbot.hardware.gamepad import GamepadSource

                self._jog_followed = GamepadSource(self._jog, self._pad)
            return teleop.follow(self._jog_followed, resume=resume)
        if teleop.source is None or teleop.stream_time() > teleop.source.duration():
            self._follow_requested, self._resume = True, resume
            return _Accepted()
        return teleop.follow(resume=resume)

    def following(self) -> bool:
        return self._follow_requested or (self._sim is not None and self._sim.teleop.following)

    def stop_following(self) -> None:
        self._follow_requested = False
        if self._sim is not None:
            demonstrated = self._sim.teleop.following
            self._sim.teleop.stop_following()
            if demonstrated:  # where everything ended is the taught placement, for @expect lines
                from teachbot.hardware.outcome import ground_truth

                self._taught = ground_truth(self._sim.workcell)

    # ------------------------------------------------------------------ the examiner (@expect): ground truth
    def placement(self, obj: str, target: str):
        from teachbot.hardware.outcome import placement

        return placement(self.sim.workcell, obj, target, self._taught)

    def beads_fraction(self, container: str) -> float:
        from teachbot.hardware.outcome import beads_fraction

        return beads_fraction(self.sim.workcell, container)

    def tilt(self, obj: str) -> tuple[float, bool]:
        from teachbot.hardware.outcome import tilt

        return tilt(self.sim.workcell, obj)

    def add_cue(self, text: str) -> None:
        """A segmentation cue ("next step") in the demonstration being recorded, at the present time."""
        self.sim.teleop.add_event("cue", text)

    def start_pour(self, direction: str):
        """"start to pour to right/left" while following (§5.2.2): recorded as a structured command."""
        return self.sim.teleop.start_pour(direction)

    def stop_pour(self) -> None:
        self.sim.teleop.stop_pour()

    def recording(self) -> dict | None:
        """The demonstration being (or last) recorded, ``teachbot-demonstration/1``."""
        return self.sim.teleop.recording() if self._sim is not None else None

    def dropped_hand_poses(self) -> int:
        """Datagrams that were not hand poses since following began (UDP only)."""
        return self._udp.malformed if self._udp is not None else 0

    def attach_stream(self, path: Path) -> list[str]:
        """``@teleop path``: start streaming a hand-pose file (CSV or demonstration record)."""
        from teachbot.hardware.teleoperation import RecordedHandStream

        stream = RecordedHandStream.from_file(path)
        teleop = self.sim.teleop
        teleop.attach(stream)
        if self._follow_requested:
            self._follow_requested = False
            verdict = teleop.follow(resume=self._resume)
            if not verdict:
                return [f"I cannot follow you: {verdict.reason}."]
        return []

    def replay(self, record: dict, start: float, end: float) -> bool:
        """Move the arm along the demonstration from ``start`` to ``end`` s (the learning stage's help, §7.1.1.4).

        Every pose goes through the safety unit like any other command; a refused one is skipped.
        """
        from teachbot.hardware.interfaces import GripperState

        sim = self.sim
        arm = sim.arm
        if sim.teleop.following:
            sim.teleop.stop_following()
        if not arm.acquire("learning"):
            return False
        try:
            samples = record["samples"]
            grip = None
            for t, pose, closed in zip(samples["t"], samples["pose"], samples["gripper"]):
                if t < start or t > end:
                    continue
                arm.move_towards("learning", pose)
                if closed != grip:
                    arm.set_gripper("learning", GripperState.CLOSED if closed else GripperState.OPEN)
                    grip = closed
                sim.workcell.step_period()
            sim.wait_idle(timeout=5.0)
        finally:
            arm.release("learning")
        return True

    # ------------------------------------------------------------------ performing a learned task (§4.2.6)
    @property
    def performer(self):
        if self._performer is None:
            from teachbot.execution.performer import TaskPerformer

            self._performer = TaskPerformer(self.sim.arm)
        return self._performer

    def robot_pose(self) -> tuple[float, ...]:
        return self.sim.arm.pose()

    def sim_time(self) -> float:
        return self.sim.time if self._sim is not None else 0.0

    def check_task_path(self, path, skills=()):
        """Reachability of every path point with continuous IK branches (no forearm flips)."""
        if self.sim.teleop.following:
            self.sim.teleop.stop_following()
        return self.performer.check(path, self.sim.arm.commanded_joints(), skills)

    def start_task(self, path, skills, primitives, speed_scale: float, reachability=None):
        from teachbot.execution.following import FollowerSettings

        if self.sim.teleop.following:
            self.sim.teleop.stop_following()
        self.sim.arm.reset_stop()  # a new, explicit command after an emergency stop
        self.performer.drain_events()  # what an earlier, abandoned run left unread is not this run's
        verdict = self.performer.start(path, skills, primitives, FollowerSettings(speed_scale=speed_scale),
                                       reachability=reachability)
        if verdict:
            self.sim.workcell.window.show_path(path.positions)
        return verdict

    # ------------------------------------------------------------------ a part done by the robot inside a demonstration
    def check_part_path(self, path, skills=()):
        """Reachability of a path from the arm's present joints, without ending the following."""
        return self.performer.check(path, self.sim.arm.commanded_joints(), skills)

    def perform_part(self, text: str, path, skills, primitives, speed_scale: float, reachability=None):
        """"you do X" while following: the teleoperation hands the arm over (its recording goes on)
        and the performer runs ``path``; if it cannot start, the teacher's hand has the arm again."""
        from teachbot.execution.following import FollowerSettings

        verdict = self.sim.teleop.hand_over(text)
        if not verdict:
            return verdict
        self.performer.drain_events()
        verdict = self.performer.start(path, skills, primitives, FollowerSettings(speed_scale=speed_scale),
                                       reachability=reachability)
        if not verdict:
            self.sim.teleop.take_back(text)
        return verdict

    def end_part(self, text: str):
        """The robot's part is over (finished, refused or stopped): the teacher's hand follows again."""
        if self._performer is not None and self._performer.running:
            self._performer.abort()
        return self.sim.teleop.take_back(text)

    def add_robot_cue(self, text: str, at: float) -> None:
        """A cue the robot itself gives where a step it performs inside a demonstration began
        (``at``: simulated time, as the performer's events carry it)."""
        teleop = self.sim.teleop
        teleop.add_event("cue", text, t=max(0.0, teleop.elapsed() - (self.sim.time - float(at))), by="robot")

    def task_events(self) -> list:
        return self._performer.drain_events() if self._performer is not None else []

    def task_follower(self):
        return self._performer.follower if self._performer is not None and self._performer.running else None

    def task_recording(self) -> dict | None:
        return self._performer.recording() if self._performer is not None else None

    def note_task_event(self, kind: str, text: str) -> None:
        if self._performer is not None and self._performer.running:
            self._performer.add_event(kind, text)

    def task_path_changed(self) -> None:
        if self._performer is not None:
            self._performer.path_changed()
            if self._performer.path is not None:
                self.sim.workcell.window.show_path(self._performer.path.positions)

    def pause_task(self) -> None:
        if self._performer is not None:
            self._performer.pause()

    def resume_task(self) -> None:
        """"continue" after "stop here" or "stop": the run goes on from where it stood."""
        if self._performer is not None:
            self.sim.arm.reset_stop()
            self._performer.resume()

    def task_paused(self) -> bool:
        return self._performer is not None and self._performer.running and self._performer.paused

    def recover(self) -> list[str]:
        """After a run was stopped half-way: put down what the hand holds (lowered until something
        supports it), open, rise and go back to the scene's start pose, every motion through the
        safety unit. Returns what the robot did, for the teacher."""
        from teachbot.hardware.interfaces import GripperState
        from teachbot.hardware.safety import start_configuration

        sim = self.sim
        arm, cell = sim.arm, sim.workcell
        self.abort_task()
        arm.reset_stop()
        done: list[str] = []
        if not arm.acquire("recovery"):
            return done
        try:
            held = cell.held_body()
            if held is not None:
                pose = list(arm.pose())
                for _ in range(30):  # 5 mm at a time, 150 mm at most
                    if cell.support_force(held) > RECOVERY_SUPPORT_N:
                        break
                    pose[2] -= 0.005
                    if not arm.move_to("recovery", pose, speed_scale=0.3):
                        break
                done.append(f"put_down:{held.scene_object.name or held.spec.model}")
            if arm.gripper == GripperState.CLOSED:
                arm.set_gripper("recovery", GripperState.OPEN)
                cell.advance(0.8)
            up = list(arm.pose())
            up[2] += 0.10
            arm.move_to("recovery", up, speed_scale=0.5)
            joints, verdict = start_configuration(cell.scene.robot_start)
            if joints is not None and arm.move_joints_to("recovery", joints, speed_scale=0.5):
                done.append("start_pose")
        finally:
            arm.release("recovery")
        return done

    def abort_task(self) -> None:
        if self._performer is not None and self._performer.running:
            self._performer.abort()

    # ------------------------------------------------------------------ simulated time
    def advance_stream_to(self, t: float) -> None:
        """``T@t``: run until the stream has played ``t`` seconds."""
        if self._sim is None or self._sim.teleop.source is None:
            return
        teleop = self._sim.teleop
        self._sim.run_until(lambda: teleop.stream_time() >= t, timeout=max(0.0, t - teleop.stream_time()) + 1.0)

    def wait(self, what: str) -> None:
        """``@wait SECONDS | teleop | idle | task`` (task: until the learned task's run has ended)."""
        sim = self.sim
        if what == "task":
            sim.run_until(lambda: self._performer is None or not self._performer.running)
        elif what == "teleop":
            sim.run_until(lambda: sim.teleop.source is None or sim.teleop.stream_time() > sim.teleop.source.duration())
        elif what == "idle":
            sim.wait_idle()
        else:
            sim.advance(float(what))

    def stop(self) -> None:
        """Emergency stop: halts motion within one control period. A run of a learned task is held
        where it is (paused), so "continue" can go on from there and "it is ready" can start afresh."""
        self._follow_requested = False
        self.pause_task()
        if self._sim is not None:
            if self._sim.teleop.following:
                self._sim.teleop.stop_following()
            self._sim.arm.stop()
