"""Writes the hand-pose streams the transcripts teleoperate with (run from the project root).

A scripted hand, not a person: minimum-jerk reaches between grasp and release poses
computed from the scene file (never from a running simulator), at 50 Hz. The cue
times printed at the end are what the transcripts say with ``T@…``.

    python transcripts/demos/make_hand_streams.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.hardware.models import PLACEMAT_SIZE
from teachbot.hardware.scene import PLATFORM_TOP_Z, load_scene
from teachbot.hardware.teleoperation import write_csv
from teachbot.hardware.trajectories import Waypoint, block_grasp_pose, hold, offset, waypoint_stream

HERE = Path(__file__).resolve().parent


def _on_placemat(mat_pose, along: float) -> tuple[float, ...]:
    """A block's pose on the placemat, ``along`` metres along the placemat's long side, same yaw."""
    shift = Rotation.from_quat(mat_pose[3:]).apply([along, 0.0, 0.0])
    return (mat_pose[0] + shift[0], mat_pose[1] + shift[1], mat_pose[2] + PLACEMAT_SIZE[2] + 0.003, *mat_pose[3:])


def pick_and_place(grasp, place) -> list[Waypoint]:
    return [
        Waypoint(offset(grasp, dz=0.15), 2.2),  # turn the hand well above the block, then go down
        Waypoint(offset(grasp, dz=0.05), 1.0),
        Waypoint(grasp, 0.8),
        hold(grasp, 0.8, 1),
        Waypoint(offset(grasp, dz=0.12), 1.3, 1),
        Waypoint(offset(place, dz=0.12), 2.6, 1),
        Waypoint(place, 1.4, 1),
        hold(place, 0.7, 0),
        Waypoint(offset(place, dz=0.10), 1.1, 0),
    ]


def lay_out_table() -> None:
    scene = load_scene("lay_out_table_demo")
    poses = {o.model: o.pose for o in scene.objects}
    knife_place = block_grasp_pose(_on_placemat(poses["placemat"], -0.07))
    fork_place = block_grasp_pose(_on_placemat(poses["placemat"], 0.07))
    # (offsets along the placemat's long side: both places stay within the arm's reach)
    plan = pick_and_place(block_grasp_pose(poses["knife"]), knife_place)
    plan += pick_and_place(block_grasp_pose(poses["fork"]), fork_place)
    samples = waypoint_stream(scene.robot_start, plan)
    write_csv(HERE / "lay_out_table_hand.csv", samples)
    starts = np.cumsum([0.0] + [w.duration for w in plan])
    # cues: each pick-and-place is "pick up" (first five waypoints) then "place" (last four)
    print("lay_out_table cues at", [round(float(starts[i]) + 0.3, 1) for i in (0, 5, 9, 14)],
          "end", round(float(starts[-1]), 1))


def fork_after_robot_part() -> None:
    """Issue 20, "you do lay out knife": a hand that holds still (while the robot lays out the knife
    and the arm comes back to it), then lays out the fork as in ``lay_out_table``; and a hand that
    only holds still, followed while the robot does its part."""
    scene = load_scene("lay_out_table_demo")
    poses = {o.model: o.pose for o in scene.objects}
    fork_place = block_grasp_pose(_on_placemat(poses["placemat"], 0.07))
    plan = [hold(scene.robot_start, 2.0, 0), *pick_and_place(block_grasp_pose(poses["fork"]), fork_place)]
    write_csv(HERE / "fork_after_robot_part_hand.csv", waypoint_stream(scene.robot_start, plan))
    write_csv(HERE / "hand_still.csv", waypoint_stream(scene.robot_start, [hold(scene.robot_start, 1.0, 0)]))
    starts = np.cumsum([0.0] + [w.duration for w in plan])
    print("fork_after_robot_part cues at", [round(float(starts[i]) + 0.3, 1) for i in (1, 6)],
          "end", round(float(starts[-1]), 1))


def lay_out_knife() -> None:
    """Issue 20, reuse on another object: the knife laid out alone, as in ``lay_out_table`` (the task
    learned first, whose pick up and place the fork then starts from)."""
    scene = load_scene("lay_out_table_demo")
    poses = {o.model: o.pose for o in scene.objects}
    plan = pick_and_place(block_grasp_pose(poses["knife"]), block_grasp_pose(_on_placemat(poses["placemat"], -0.07)))
    write_csv(HERE / "lay_out_knife_hand.csv", waypoint_stream(scene.robot_start, plan))
    starts = np.cumsum([0.0] + [w.duration for w in plan])
    print("lay_out_knife cues at", [round(float(starts[i]) + 0.3, 1) for i in (0, 5)],
          "end", round(float(starts[-1]), 1))


def pour_liquid() -> None:
    """Fig 6-9: pick up the bottle from the side, hold it beside the cup for the pour, put it back."""
    scene = load_scene("pour_liquid_demo")
    poses = {o.model: o.pose for o in scene.objects}
    bottle, cup = poses["bottle"], poses["cup"]
    top = PLATFORM_TOP_Z
    level = (0.0, 0.0, 0.0, 1.0)  # approach horizontal along +x, fingers across the bottle
    grasp = (bottle[0] + 0.012, bottle[1], top + 0.10, *level)
    beside_cup = (cup[0], cup[1] + 0.09, top + 0.23, *level)  # rolling right pours toward the cup
    plan = [
        Waypoint(offset(grasp, dx=-0.13), 2.6),
        Waypoint(grasp, 1.3),
        hold(grasp, 0.8, 1),
        Waypoint(offset(grasp, dz=0.13), 1.3, 1),
        Waypoint(beside_cup, 2.6, 1),
        hold(beside_cup, 12.0, 1),  # "start to pour to right" … "stop pouring" … turned back
        Waypoint(offset(grasp, dz=0.13), 2.6, 1),
        Waypoint(offset(grasp, dz=0.003), 1.3, 1),
        hold(offset(grasp, dz=0.003), 0.7, 0),
        Waypoint(offset(grasp, dx=-0.12, dz=0.003), 1.3, 0),
    ]
    samples = waypoint_stream(scene.robot_start, plan)
    write_csv(HERE / "pour_liquid_hand.csv", samples)
    starts = np.cumsum([0.0] + [w.duration for w in plan])
    print("pour_liquid cues at", [round(float(starts[i]) + 0.3, 1) for i in (0, 3, 6)],
          "pour from", round(float(starts[5]) + 0.5, 1), "to", round(float(starts[5]) + 0.5 + 95 / 20 + 1.5, 1),
          "end", round(float(starts[-1]), 1))


def point_at_spatula() -> None:
    """Stage 1 pointing: the gripper brought 100 mm above the spatula (no name yet) in the
    ``workcell`` scene, looking down on it, and held there."""
    scene = load_scene("workcell")
    spatula = next(o.pose for o in scene.objects if o.model == "spatula")
    over = offset(block_grasp_pose(spatula, tilt_deg=80), dz=0.10)
    samples = waypoint_stream(scene.robot_start, [Waypoint(over, 3.0), hold(over, 1.0, 0)])
    write_csv(HERE / "point_at_spatula.csv", samples)


if __name__ == "__main__":
    lay_out_table()
    pour_liquid()
    point_at_spatula()
    fork_after_robot_part()
    lay_out_knife()
