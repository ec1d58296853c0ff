"""`teachbot bench sim`: how fast the simulated workcell runs headless (§5.2.1 setup).

* ``steps_per_s``, ``real_time_factor``: the ``workcell`` scene (arm, platform, seven
  objects, no beads) while the arm moves back and forth under motion control.
* ``real_time_factor_beads``: the same with the bottle's 100 beads.
* ``real_time_factor_pouring`` and ``beads_in_cup_fraction``: a scripted teleoperated
  pour (grasp, lift, 95° pour, hold), where the beads flow.
Targets on this 2-core machine: ≥ 10× real time without beads, ≥ 1× with them.

What makes the beads affordable (:class:`~teachbot.hardware.workcell.WorkcellConfig`): free
bodies are plain rigid bodies (maximal coordinates), contact points are kept only up to 5 mm,
and a container standing untouched with slow beads inside sleeps with them until something
touches it — so the beads cost nearly nothing until the bottle is grasped, and while they
flow they are solved by the cheap rigid-body solver. The figures depend on the machine's
load (2 shared cores): report them with ``uptime``.
"""

from __future__ import annotations

import math
import sys
import time

SIM_SECONDS = 8.0
BEADS = 100


def _moving_run(beads: int, seconds: float) -> dict:
    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    with Workcell(WorkcellConfig(beads=beads), load_scene("workcell")) as cell:
        arm = SimulatedArm(cell)
        arm.acquire("bench")
        home = arm.commanded_joints()
        other = (home[0] + 0.6, home[1] + 0.15, home[2] - 0.2, home[3], home[4] + 0.2, home[5] + 0.5)
        steps0, t0 = 0, cell.time
        wall = time.perf_counter()
        toggle = False
        while cell.time - t0 < seconds:
            if not arm.moving:
                arm.move_joints("bench", other if not toggle else home)
                toggle = not toggle
            cell.step_period()
            steps0 += cell.config.substeps
        elapsed = time.perf_counter() - wall
        return {"steps": steps0, "sim_s": cell.time - t0, "wall_s": elapsed}


def pour_trial(beads: int = BEADS) -> dict:
    """A teleoperated pour beside the cup; the beads are counted where they end up."""
    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.pour import PourSkill
    from teachbot.hardware.scene import (
        PLATFORM_TOP_Z,
        Scene,
        SceneObject,
        platform_object,
    )
    from teachbot.hardware.teleoperation import RecordedHandStream, TeleoperationAgent
    from teachbot.hardware.trajectories import Waypoint, hold, waypoint_stream
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    z = PLATFORM_TOP_Z
    scene = Scene([platform_object(), SceneObject("bottle", "bottle", (0.70, 0.12, z, 0, 0, 0, 1)),
                   SceneObject("cup", "cup", (0.70, -0.12, z, 0, 0, 0, 1))],
                  (0.575, 0.0, 0.609, 0, 0, 0, 1), "pour")  # the Pour Liquid demonstration's start pose
    with Workcell(WorkcellConfig(beads=beads), scene) as cell:
        teleop = TeleoperationAgent(SimulatedArm(cell), pour=PourSkill(speed=math.radians(30)))
        level = (0.0, 0.0, 0.0, 1.0)
        grasp = (0.712, 0.12, z + 0.10, *level)
        # the tool 90 mm beside the cup's axis: the beads leave the mouth (60 mm further) at
        # ~0.4 m/s and land ~60 mm beyond it, in the middle of the cup
        beside = (0.70, -0.12 + 0.09, z + 0.23, *level)
        plan = [Waypoint((0.58, 0.12, z + 0.10, *level), 1.5), Waypoint(grasp, 1.0), hold(grasp, 0.6, 1),
                Waypoint((0.712, 0.12, z + 0.23, *level), 1.0, 1), Waypoint(beside, 1.6, 1), hold(beside, 6.0, 1)]
        teleop.follow(RecordedHandStream(waypoint_stream(scene.robot_start, plan)))
        t_start, wall = cell.time, time.perf_counter()
        while teleop.elapsed() < 5.8:
            cell.step_period()
        teleop.start_pour("right")
        while teleop.elapsed() < 5.8 + 95 / 30 + 2.0:
            cell.step_period()
        teleop.stop_pour()
        teleop.stop_following()
        return {"in_cup": cell.beads_in("cup"), "beads": len(cell.beads), "sim_s": cell.time - t_start,
                "wall_s": time.perf_counter() - wall}


def measure(args) -> dict:
    quick = bool(getattr(args, "quick", False))  # a few seconds: shorter runs, no pour
    seconds = SIM_SECONDS / 4 if quick else SIM_SECONDS
    print("sim: workcell without beads ...", file=sys.stderr)
    plain = _moving_run(0, seconds)
    print("sim: workcell with the bottle's beads ...", file=sys.stderr)
    beads = _moving_run(BEADS, seconds / 2)
    if quick:
        return {"steps_per_s": plain["steps"] / plain["wall_s"], "real_time_factor": plain["sim_s"] / plain["wall_s"],
                "real_time_factor_beads": beads["sim_s"] / beads["wall_s"],
                "steps_per_s_beads": beads["steps"] / beads["wall_s"], "real_time_factor_pouring": None,
                "beads_in_cup_fraction": None, "timestep_s": 1.0 / 250.0, "beads": BEADS, "quick": True}
    print("sim: a teleoperated pour ...", file=sys.stderr)
    pour = pour_trial(BEADS)
    return {
        "steps_per_s": plain["steps"] / plain["wall_s"],
        "real_time_factor": plain["sim_s"] / plain["wall_s"],
        "real_time_factor_beads": beads["sim_s"] / beads["wall_s"],
        "steps_per_s_beads": beads["steps"] / beads["wall_s"],
        "real_time_factor_pouring": pour["sim_s"] / pour["wall_s"],
        "beads_in_cup_fraction": pour["in_cup"] / pour["beads"] if pour["beads"] else 0.0,
        "timestep_s": 1.0 / 250.0,
        "beads": BEADS,
    }


def report(result: dict) -> str:
    return "\n".join([
        "simulation speed, headless (targets on this 2-core machine: >= 10x without beads, >= 1x with them):",
        f"  workcell, arm moving      {result['steps_per_s']:8.0f} steps/s   {result['real_time_factor']:5.1f}x real time"
        "   (measured here before: ~11,000 steps/s, ~46x)",
        f"  with {result['beads']} beads           {result['steps_per_s_beads']:8.0f} steps/s   "
        f"{result['real_time_factor_beads']:5.1f}x real time   (before: ~1x at 50 solver iterations, ~1.3x at 15)",
        ("  pouring: not run (--quick)" if result.get("real_time_factor_pouring") is None else
         f"  pouring (beads flowing)                  {result['real_time_factor_pouring']:5.1f}x real time, "
         f"{result['beads_in_cup_fraction'] * 100:.0f} % of the beads in the cup (reference: some beads, 10 of 10)"),
    ])
