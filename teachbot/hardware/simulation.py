"""One call to get the whole simulated robot: workcell, arm, vision and teleoperation.

For the dialogue's stage machine, the REPL and transcript replay (``@scene``,
``@teleop``, ``@wait``, ``@option vision_noise=off``)::

    sim = Simulation.start("lay_out_table_demo")
    report = sim.vision.explore(known)            # "it is ready"
    sim.teleop.set_objects(report.objects)
    sim.teleop.attach(RecordedHandStream.from_file(path))   # "@teleop path": the stream's clock starts
    sim.teleop.follow()                                     # "teleoperation system follow me"
    sim.teleop.add_event("cue", "next step")                # a cue, at the record's present time
    sim.run_until(lambda: sim.teleop.stream_finished())     # "@wait teleop"
    sim.teleop.stop_following(); record = sim.teleop.recording()
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.interfaces import MotionLimits
from teachbot.hardware.scene import Scene, load_scene
from teachbot.hardware.teleoperation import TeleoperationAgent
from teachbot.hardware.vision import VisionAgent, VisionConfig
from teachbot.hardware.workcell import Workcell, WorkcellConfig


@dataclass
class Simulation:
    workcell: Workcell
    arm: SimulatedArm
    vision: VisionAgent
    teleop: TeleoperationAgent

    @classmethod
    def start(cls, scene: str | Scene | None = None, gui: bool = False, beads: int = 100,
              vision_noise: bool = True, seed: int = 0, limits: MotionLimits | None = None) -> Simulation:
        if isinstance(scene, str):
            scene = load_scene(scene)
        cell = Workcell(WorkcellConfig(gui=gui, beads=beads), scene)
        arm = SimulatedArm(cell, limits)
        config = VisionConfig(seed=seed)
        if not vision_noise:
            config = replace(config, noise_position=0.0, noise_yaw=0.0)
        return cls(cell, arm, VisionAgent(arm, config), TeleoperationAgent(arm))

    @property
    def teleoperation(self) -> TeleoperationAgent:
        return self.teleop

    def load(self, scene: str | Scene) -> None:
        """``@scene``: lay out another scene (the arm takes its start pose)."""
        if self.teleop.following:
            self.teleop.stop_following()
        self.workcell.load(load_scene(scene) if isinstance(scene, str) else scene)

    def set_vision_noise(self, on: bool) -> None:
        base = VisionConfig(seed=self.vision.config.seed)
        self.vision.config = base if on else replace(base, noise_position=0.0, noise_yaw=0.0)

    @property
    def time(self) -> float:
        return self.workcell.time

    def advance(self, seconds: float) -> None:
        """``@wait SECONDS``."""
        self.workcell.advance(seconds)

    def run_until(self, done: Callable[[], bool], timeout: float = 600.0) -> bool:
        """Advance control periods until ``done()`` (``@wait teleop``, ``@wait idle``)."""
        end = self.workcell.time + timeout
        while not done():
            if self.workcell.time >= end:
                return False
            self.workcell.step_period()
        return True

    def wait_idle(self, timeout: float = 60.0) -> bool:
        return self.run_until(lambda: not self.arm.moving and not self.teleop.pour.active, timeout)

    def close(self) -> None:
        self.workcell.close()

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["Simulation"]
