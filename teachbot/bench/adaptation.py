"""`teachbot bench adaptation`: a learned task performed in the reference's test setups (§5.2.4, §6.2),
taught and performed through the program's own path.

For each task a teaching is held with the dialogue, as at the terminal: the structure is
introduced by the scripted teacher of ``bench dialogue`` from the task file; ONE
demonstration is teleoperated in the demonstration scene (after the robot explored it) by
a scripted hand stream fed to the teleoperation agent as a file, with the vocal cues and,
for Pour Liquid, the pour commands said when they are due; the robot learns it and the
teacher answers its proposal that the steps may be done in any order ("no"; the any-order
row: "yes"). Then for every setup of Table 5-1 (Lay out Table) or Table 5-2 (Pour Liquid):
the scene is laid out and the teacher says "please perform the task … for me" and "it is
ready": the program explores (vision noise on), plans the run (``execution.plan``), checks
and performs it at full speed, Scheme II (Scheme I too on the setups the reference tested
it on). The scripted teacher's hand and the ground truth (the simulator's) are the only
parts that are not the program's. Measured against the simulator's ground truth:

* Lay out Table: success (knife and fork rest on the placemat), their alignment
  (Fig 5-4: (x, y) of the fork block's left bottom corner in a frame on the placemat's left
  bottom corner, of the knife block's right bottom corner in one on its right bottom
  corner; θ from the placemat's short edge to the block's long side) minus what the
  demonstration achieved; execution time against the demonstration's and the path length;
  agreement of executed and taught speeds in the critical episodes; flips of the forearm/wrist.
* Pour Liquid: success (at least 80 % of the beads in the cup, bottle released standing on the
  table), the tool pose at the grasp relative to the bottle and at the pour relative to the
  cup vs the demonstration's, beads in the cup.
* A full-speed run on the demonstration's own setup: its time against the demonstration's.

The placemat is symmetric: its frame is taken in the orientation (of the two the vision
may report) nearest the demonstrated one, and its "left" and "right" corners follow that
frame. ``args.quick`` runs one setup per task (for tests); ``args.setups`` or the environment
variable ``TEACHBOT_ADAPTATION_SETUPS`` ("1,3,7") choose setups; the tasks run in two
processes unless ``args.serial``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.adaptation import nearest_symmetric, round_frame

REFERENCE = {"lay_out_table": {"successes": "10/10", "mean_abs_mm": 4.4, "mean_abs_deg": 1.25},
             "pour_liquid": {"successes": "10/10", "pose_mm": 0.26, "pose_deg": 0.05}}
TARGETS = {"mean_abs_mm": 2.0, "mean_abs_deg": 0.5, "beads": 0.8}
#: Fig 5-4 alignment the scripted teacher aims for (mm, mm, deg): the fork's is the reference's;
#: the knife goes 110 mm nearer the mat's middle than the reference's (-40, 11.5), so that its
#: place stays within the simulated arm's reach in every setup (with the reference's aim, even
#: at the 864 mm reach, 7 of the 10 setups cannot follow the knife's release)
AIM = {"knife": (-150.0, 60.0, 1.0), "fork": (19.5, 26.5, -1.0)}
GRASP_TILT_DEG = 50.0  # approach tilted down this much (as block_grasp_pose: the gripper clears the block top)
GRASP_BACK = 0.0  # the finger tips this far from the block's middle toward its near end
RELEASE_SPOT = (0.62, 0.02)  # where the teacher puts the bottle back on the table
POUR_HOLD_S = 2.5
QUICK_SETUP = 2  # the setup ``--quick`` runs (for tests)
#: finger tips this high on the 160 mm bottle, a little above its middle: the weight's lever about
#: the grip (the bottle's centre of mass is 50 mm up) stays short, so the bottle does not creep
#: round the grip in the foam pads while it is rolled, held and carried (at 120 mm it did, and
#: then stood on its rim when put down)
BOTTLE_GRASP_Z = 0.09
BOTTLE_BEYOND = 0.010  # finger tips this far beyond the bottle's axis
BOTTLE_TILT_DEG = 0.0  # level: a tilted roll axis leaves the mouth above the bottom at full roll
POUR_SIDE = 0.11  # tool this far beside the cup's axis (the mouth is 70 mm above the tool point)
POUR_OUT = 0.015  # tool this far beyond the cup's axis, away from the base: the bottle's axis is
# behind the finger tips, and so its mouth comes over the cup's middle
POUR_HEIGHT = 0.23  # tool height above the cup's bottom


# --------------------------------------------------------------------------- geometry


def _yaw(pose) -> float:
    return float(Rotation.from_quat(pose[3:7]).as_euler("xyz")[2])


def _with_yaw(pose, yaw: float) -> tuple[float, ...]:
    return (*map(float, pose[:3]), *map(float, Rotation.from_euler("z", yaw).as_quat()))


def _wrap(a: float, period: float = 2 * math.pi) -> float:
    return (a + period / 2) % period - period / 2


def _compose(a, b) -> tuple[float, ...]:
    ra = Rotation.from_quat(a[3:7])
    return (*(np.asarray(a[:3]) + ra.apply(b[:3])), *(ra * Rotation.from_quat(b[3:7])).as_quat())


def _inverse(a) -> tuple[float, ...]:
    r = Rotation.from_quat(a[3:7]).inv()
    return (*(-r.apply(a[:3])), *r.as_quat())


def relative(frame, pose) -> tuple[float, ...]:
    """``pose`` expressed in ``frame``."""
    return _compose(_inverse(frame), pose)


def pose_difference(a, b) -> tuple[float, float]:
    """(mm, deg) between two poses."""
    dp = float(np.linalg.norm(np.subtract(a[:3], b[:3]))) * 1000.0
    dr = math.degrees((Rotation.from_quat(a[3:7]).inv() * Rotation.from_quat(b[3:7])).magnitude())
    return dp, dr


def alignment(block_pose, mat_pose, side: str) -> tuple[float, float, float]:
    """Fig 5-4 alignment (mm, mm, deg) of a block on the placemat; ``side`` "left" (fork: its left
    bottom corner in the frame on the mat's left bottom corner) or "right" (knife)."""
    from teachbot.hardware.models import BLOCK_SIZE, PLACEMAT_SIZE

    mx, my = PLACEMAT_SIZE[0] / 2, PLACEMAT_SIZE[1] / 2
    local = relative(mat_pose, block_pose)
    c = np.asarray(local[:2])
    yaw = _yaw(local)
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-u[1], u[0]])
    hx, hy = BLOCK_SIZE[0] / 2, BLOCK_SIZE[1] / 2
    corners = [c + sx * hx * u + sy * hy * v for sx in (-1, 1) for sy in (-1, 1)]
    if side == "left":
        corner = min(corners, key=lambda p: p[0] + p[1])
        origin = np.array([-mx, -my])
    else:
        corner = min(corners, key=lambda p: -p[0] + p[1])
        origin = np.array([mx, -my])
    x, y = (corner - origin) * 1000.0
    theta = math.degrees(_wrap(yaw - math.pi / 2, math.pi))  # from the short edge (local y) to the long side
    return float(x), float(y), float(theta)


def _place_from_alignment(mat_pose, aim, side: str) -> tuple[float, ...]:
    """The block pose (bottom centre) on the mat whose Fig 5-4 alignment is ``aim``; the block's
    +x axis (the grasp's approach) turned to the mat's −y side."""
    from teachbot.hardware.models import BLOCK_SIZE, PLACEMAT_SIZE

    mx, my = PLACEMAT_SIZE[0] / 2, PLACEMAT_SIZE[1] / 2
    x, y, theta = aim[0] / 1000.0, aim[1] / 1000.0, math.radians(aim[2])
    yaw = -math.pi / 2 + theta  # long side along the mat's short edge
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-u[1], u[0]])
    hx, hy = BLOCK_SIZE[0] / 2, BLOCK_SIZE[1] / 2
    origin = np.array([-mx, -my]) if side == "left" else np.array([mx, -my])
    corner = origin + np.array([x, y])
    # the corner is c ± hx·u ± hy·v; pick the centre whose matching corner is ``corner``
    for sx in (-1, 1):
        for sy in (-1, 1):
            c = corner - sx * hx * u - sy * hy * v
            corners = [c + a * hx * u + b * hy * v for a in (-1, 1) for b in (-1, 1)]
            key = (lambda p: p[0] + p[1]) if side == "left" else (lambda p: -p[0] + p[1])
            if np.allclose(min(corners, key=key), corner):
                local = (float(c[0]), float(c[1]), PLACEMAT_SIZE[2] + 0.003, *Rotation.from_euler("z", yaw).as_quat())
                return _compose(mat_pose, local)
    raise AssertionError("no block centre matches the alignment")


# --------------------------------------------------------------------------- the demonstrations


def _lay_out_table_plan(scene, items=("knife", "fork")):
    from teachbot.hardware.trajectories import Waypoint, block_grasp_pose, hold, offset

    poses = {o.name: o.pose for o in scene.objects}
    plan, cues = [], []
    t = 0.0
    for name, side in (("knife", "right"), ("fork", "left")):
        if name not in items:
            continue
        grasp = block_grasp_pose(poses[name], tilt_deg=GRASP_TILT_DEG)
        approach = Rotation.from_quat(grasp[3:]).apply([1.0, 0.0, 0.0])
        back = -GRASP_BACK * approach[:2] / np.linalg.norm(approach[:2])
        grasp = (grasp[0] + back[0], grasp[1] + back[1], *grasp[2:])
        hand_in_block = relative(poses[name], grasp)
        place_block = _place_from_alignment(poses["placemat"], AIM[name], side)
        place = _compose(place_block, hand_in_block)
        approach = Rotation.from_quat(grasp[3:]).apply([1.0, 0.0, 0.0])
        dock = (*(np.asarray(grasp[:3]) - 0.09 * approach), *grasp[3:])  # the last 90 mm along the approach
        steps = [
            Waypoint(offset(dock, dz=0.08), 2.4),
            Waypoint(dock, 1.2),
            Waypoint(grasp, 1.4),
            hold(grasp, 0.8, 1),
            Waypoint(offset(grasp, dz=0.19), 1.6, 1),  # well above the blocks standing around
            Waypoint(offset(place, dz=0.19), 2.8, 1),
            Waypoint(offset(place, dz=0.04), 1.6, 1),
            Waypoint(place, 1.0, 1),
            hold(place, 0.7, 0),
            Waypoint(offset(place, dz=0.10), 1.2, 0),
        ]
        cues.append(t + 0.3)
        cues.append(t + sum(w.duration for w in steps[:5]) + 0.3)
        t += sum(w.duration for w in steps)
        plan += steps
    texts = ["first step"] + ["next step"] * (len(cues) - 1)
    return plan, list(zip(cues, texts)), []


def _pour_liquid_plan(scene):
    from teachbot.hardware.pour import PourSkill
    from teachbot.hardware.scene import PLATFORM_TOP_Z
    from teachbot.hardware.trajectories import Waypoint, hold, offset

    poses = {o.name: o.pose for o in scene.objects}
    bottle, cup = np.asarray(poses["bottle"][:3]), np.asarray(poses["cup"][:3])
    yaw = math.atan2(bottle[1], bottle[0])
    # approach along the bottle's direction from the base, level (the wrist stays within reach
    # when the bottle stands at the platform's far edge)
    rot = Rotation.from_euler("zy", [yaw, math.radians(BOTTLE_TILT_DEG)])
    quat = tuple(rot.as_quat())
    x_axis, y_axis = rot.apply([1.0, 0, 0]), rot.apply([0, 1.0, 0])
    grasp = (*(bottle + x_axis * BOTTLE_BEYOND + [0, 0, BOTTLE_GRASP_Z]), *quat)
    dock = (*(np.asarray(grasp[:3]) - x_axis * 0.09), *quat)
    # the tool beside the cup on the side the bottle's mouth rolls away from (tool −Y for "right")
    flat = np.array([y_axis[0], y_axis[1], 0.0]) / np.linalg.norm(y_axis[:2])
    out = np.array([x_axis[0], x_axis[1], 0.0]) / np.linalg.norm(x_axis[:2])
    pour = (*(cup + flat * POUR_SIDE + out * POUR_OUT + [0, 0, POUR_HEIGHT]), *quat)
    release = (RELEASE_SPOT[0], RELEASE_SPOT[1], PLATFORM_TOP_Z + BOTTLE_GRASP_Z + 0.002, *quat)
    skill = PourSkill()
    pour_time = skill.angle_target / skill.speed
    lift = offset(grasp, dz=0.12)
    steps = [
        Waypoint(offset(dock, dz=0.08), 2.6),
        Waypoint(dock, 1.2),
        Waypoint(grasp, 1.6),
        hold(grasp, 0.8, 1),
        Waypoint(lift, 1.4, 1),
        Waypoint(offset(pour, dz=0.05), 3.0, 1),
        Waypoint(pour, 1.2, 1),
        hold(pour, 0.5, 1),
    ]
    t_pour = sum(w.duration for w in steps)
    steps.append(hold(pour, pour_time + POUR_HOLD_S + pour_time + 0.8, 1))  # the skill rolls, holds, rolls back
    t_lift = sum(w.duration for w in steps)
    steps += [
        Waypoint(offset(pour, dz=0.03), 0.8, 1),
        Waypoint(offset(release, dz=0.10), 3.0, 1),
        Waypoint(offset(release, dz=0.03), 1.2, 1),
        Waypoint(release, 1.0, 1),
        hold(release, 0.7, 0),
        Waypoint(offset(release, dz=0.10), 1.2, 0),
    ]
    cues = [(0.3, "first step"), (2.6 + 1.2 + 1.6 + 0.8 + 0.3, "next step"), (t_lift + 0.3, "next step")]
    commands = [(t_pour, "start"), (t_pour + pour_time + POUR_HOLD_S, "stop")]
    return steps, cues, commands


def record_demonstration(sim, task: str, known, items=("knife", "fork")) -> dict:
    """Explore the demonstration scene, then teleoperate the task with the scripted hand (directly on
    the simulation's agents: for tests of the performer; the benchmark teaches through the dialogue)."""
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.teleoperation import RecordedHandStream
    from teachbot.hardware.trajectories import waypoint_stream

    scene = load_scene(f"{task}_demo")
    sim.load(scene)
    report = sim.vision.explore(known)
    teleop = sim.teleop
    teleop.set_objects(report.objects)
    plan, cues, commands = _lay_out_table_plan(scene, items) if task == "lay_out_table" else _pour_liquid_plan(scene)
    if not teleop.follow(RecordedHandStream(waypoint_stream(scene.robot_start, plan), f"{task}-hand")):
        raise RuntimeError("the teleoperation did not start")
    pending = sorted([(t, "cue", text) for t, text in cues] + [(t, "pour", what) for t, what in commands])
    while not teleop.stream_finished():
        while pending and teleop.elapsed() >= pending[0][0]:
            _, kind, text = pending.pop(0)
            if kind == "cue":
                teleop.add_event("cue", text)
            elif text == "start":
                teleop.start_pour("right")
            else:
                teleop.stop_pour()
        sim.workcell.step_period()
    sim.workcell.advance(0.4)
    teleop.stop_following()
    return teleop.recording()


# --------------------------------------------------------------------------- teaching through the program


@dataclass
class Taught:
    """A task taught to the program as a teacher would, ready to be performed on new setups."""

    task: str
    name: str  # the task's name in the knowledge base
    manager: object  # the DialogueManager
    robot: object  # its RobotSide (its simulation is the examiner's ground truth)
    learned: object  # the LearnedTask the knowledge base holds
    record: dict  # the kept demonstration
    demo_truth: dict  # ground truth measured after the demonstration
    demo_objects: dict  # name -> pose the demonstration's exploration estimated
    any_order: bool = False


def _say(manager, text: str) -> list[str]:
    return list(manager.handle_text(text).utterances)


def teach(task: str, seed: int, workdir: Path, *, any_order: bool = False) -> Taught:
    """Teach ``task`` through the dialogue, the way a teacher at the terminal would: the introduction
    answered by the scripted teacher of ``bench dialogue`` from the task's structure file, the
    demonstration teleoperated by a scripted hand stream fed to the teleoperation agent as a file
    (``@teleop``) with its cues and pour commands said when they are due (``T@``), learning, and
    "yes" (or "no") to the robot's proposal that the steps may be done in any order."""
    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.bench.dialogue import DATA, ScriptedTeacher
    from teachbot.execution.learned import load_learned
    from teachbot.hardware.interfaces import GripperState
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.teleoperation import write_csv
    from teachbot.hardware.trajectories import waypoint_stream
    from teachbot.robot_side import RobotSide

    structure = json.loads((DATA / f"{task}.json").read_text(encoding="utf-8"))
    robot = RobotSide(f"{task}_demo", vision_noise=True, seed=seed, beads=100 if task == "pour_liquid" else 0)
    manager = build_manager(open_knowledge_base(workdir / "kb.sqlite"), {}, robot=robot)
    for line in ("hi robot", "I would like to teach you a task", "it is ready", "no"):
        reply = _say(manager, line)
    teacher = ScriptedTeacher(structure)
    for _ in range(400):
        if manager.current != "introduction":
            break
        reply = _say(manager, teacher.answer(reply))
    for _ in range(3):
        if manager.current == "demonstration":
            break
        _say(manager, "go to the next teaching and learning stage")
    if manager.current != "demonstration":
        raise RuntimeError(f"the introduction did not lead to the demonstration ({manager.current})")
    scene = load_scene(f"{task}_demo")
    _say(manager, "it is ready")
    plan, cues, commands = _lay_out_table_plan(scene) if task == "lay_out_table" else _pour_liquid_plan(scene)
    hand = workdir / f"{task}_hand.csv"
    write_csv(hand, waypoint_stream(scene.robot_start, plan))
    said = _say(manager, "teleoperation system follow me")
    said += manager.teleop(hand)
    sim = robot.sim
    teleop = sim.teleop
    if not teleop.following:
        raise RuntimeError(f"the teleoperation did not start: {said}")
    words = {"start": "start to pour to right", "stop": "stop pouring"}
    pending = sorted([(t, text) for t, text in cues] + [(t, words[what]) for t, what in commands])
    engaged: dict = {}
    closed = False

    def period() -> None:
        nonlocal closed
        sim.workcell.step_period()
        now_closed = sim.arm.gripper == GripperState.CLOSED
        if now_closed and not closed and task == "pour_liquid":
            engaged.setdefault("grasp", (sim.arm.pose(), _body_pose(sim, "bottle")))
        closed = now_closed

    for t, text in pending:
        while teleop.stream_time() < t:
            period()
        _say(manager, text)
        if text.startswith("start to pour") and task == "pour_liquid":
            engaged.setdefault("pour", (sim.arm.pose(), _body_pose(sim, "cup")))
    while not teleop.stream_finished():
        period()
    sim.workcell.advance(0.4)
    said = _say(manager, "teleoperation system stop following me")
    record = teleop.recording()
    truth = _truth_after_demo(sim, task, record)
    said = _say(manager, "yes I am")
    for _ in range(5):  # the robot's proposals: the steps may be done in any order
        if manager.current != "learning":
            break
        said = _say(manager, "yes" if any_order else "no")
    if manager.current != "practice":
        raise RuntimeError(f"learning the {task} demonstration failed: {' | '.join(said)}")
    task_id = manager.ctx.task_id
    learned = load_learned(manager.kb, task_id)
    est = {o["name"]: tuple(o["pose"]) for o in record["objects"] if o.get("name")}
    gen = learned.generalization
    for key, obj, kind in (("grasp", "bottle", "close"), ("pour", "cup", "pour")):
        skill = next((sk for sk in learned.skills if sk.kind == kind), None)
        if key in engaged and skill is not None:
            _, gt = engaged[key]
            h = min(skill.index, len(gen.t) - 1)
            tool = (*map(float, gen.positions[h]), *map(float, gen.quaternions[h]))
            truth[f"{obj}_pose"] = gt
            truth[f"{key}_rel"] = relative(gt, tool)
            truth[f"{key}_rel_est"] = relative(est[obj], tool)
    return Taught(task, structure["name"], manager, robot, learned, record, truth, est, any_order)


def _body_pose(sim, name):
    cell = sim.workcell
    return cell.object_pose(cell.body(name))


def _truth_after_demo(sim, task: str, record: dict) -> dict:
    cell = sim.workcell
    if task == "lay_out_table":
        est = {o["name"]: o["pose"] for o in record["objects"] if o.get("name")}
        mat = nearest_symmetric(_body_pose(sim, "placemat"), _yaw(est["placemat"]), math.pi)
        return {name: alignment(_body_pose(sim, name), mat, side)
                for name, side in (("knife", "right"), ("fork", "left"))}
    return {"beads_in_cup": cell.beads_in("cup"), "beads": len(cell.beads)}


def _critical_speed_agreement(path, record: dict) -> dict:
    """Executed vs taught linear speed in the critical episodes (moving samples only)."""
    t = np.asarray(record["samples"]["t"])
    pos = np.asarray(record["samples"]["pose"])[:, :3]
    prog = np.asarray(record["progress"])
    if len(t) < 3:
        return {"correlation": None, "mean_relative_error": None}
    v = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9)
    s = prog[:-1]
    taught = np.asarray(path.linear_speed)[s]
    mask = np.asarray(path.critical)[s] & (taught > 0.01)
    mask &= np.r_[prog[1:-1] != prog[:-2], False] | np.r_[False, prog[2:] != prog[1:-1]] if len(prog) > 2 else mask
    if mask.sum() < 10:
        return {"correlation": None, "mean_relative_error": None, "samples": int(mask.sum())}
    ex, ta = v[mask], taught[mask]
    corr = float(np.corrcoef(ex, ta)[0, 1]) if np.std(ex) > 0 and np.std(ta) > 0 else None
    return {"correlation": corr, "mean_relative_error": float(np.median(np.abs(ex - ta) / ta)),
            "samples": int(mask.sum())}


def run_setup(taught: Taught, setup: int | None, scheme: str = "II") -> dict:
    """Lay out a setup (``None``: the demonstration's own) and ask the program to perform the task
    there ("please perform the task … for me", "it is ready"): it explores, plans, checks and
    performs at full speed by its own path; the outcome is measured on the simulator."""

    task, manager, sim = taught.task, taught.manager, taught.robot.sim
    scene_name = f"{task}_demo" if setup is None else f"{task}_setup_{setup}"
    manager.set_option("scheme", scheme)
    manager.set_option("scene", scene_name)
    out: dict = {"setup": setup if setup is not None else "demonstration", "scheme": scheme, "success": False}
    said = _say(manager, f"please perform the task {taught.name} for me")
    if manager.current != "perform" and any("shall i leave" in u.lower() for u in said):
        said = _say(manager, "yes")
    if manager.current != "perform":
        out["problem"] = " | ".join(said)
        return out
    performer = taught.robot.performer
    said = _say(manager, "it is ready")
    state = manager.ctx.memory.perform
    run = getattr(state, "run", None)
    if run is None or not performer.running:
        out["problem"] = " | ".join(said)
        _say(manager, "no")  # back to the greeting
        return out
    plan = run.plan
    at_start = {o: _body_pose(sim, o) for o in ("bottle", "cup") if sim.workcell.body(o) is not None}
    reach = performer.reachability
    out.update({"replanned": len(reach.replanned), "path_flips": reach.flips,
                "unreachable_critical": reach.unreachable_critical, "path_length_m": round(plan.length_m, 3),
                "order": list(plan.order) if plan.order else None,
                "primitives_announced": [name for _, name in plan.primitives]})
    kinds = {s.index: s.kind for s in plan.skills}
    t_start = sim.workcell.time
    sim.run_until(lambda: not performer.running, timeout=400)
    out["execution_s"] = round(sim.workcell.time - t_start, 2)
    sim.workcell.advance(1.0)
    ended = manager.poll().utterances  # the perform stage takes the end of the run
    if not any("finished the task" in u for u in ended):
        out["problem"] = " | ".join(ended)
    engaged = {}
    objects = {o["name"]: tuple(o["pose"]) for o in performer.objects if o.get("name")}
    for index, tool in performer.engaged_poses.items():
        key, obj = {"close": ("grasp", "bottle"), "pour": ("pour", "cup")}.get(kinds.get(index), (None, None))
        if task == "pour_liquid" and key is not None and key not in engaged and obj in objects:
            gt = round_frame(at_start[obj], taught.demo_truth[f"{obj}_pose"])  # it stood still until engaged
            est = round_frame(objects[obj], taught.demo_objects[obj])
            engaged[key] = (tool, gt, est)
    record = performer.recording()
    out["executed_flips"] = performer.executed_flips
    out["violations"] = len(sim.arm.violations)
    out["refusals"] = list(performer.refusals)
    out["speed_agreement"] = _critical_speed_agreement(plan.path, record)
    out["finished"] = out.get("problem") is None
    if task == "lay_out_table":
        from teachbot.hardware.models import PLACEMAT_SIZE

        true_mat = _body_pose(sim, "placemat")
        best = None
        # the placemat turned by half a turn is the same placemat (the plan may read it either
        # way round, whichever the arm can follow): measured against the reading that fits best
        for turn in (0.0, math.pi):
            mat = nearest_symmetric(true_mat, _yaw(objects["placemat"]) + turn, math.pi)
            diffs, on_mat, aligned = {}, True, {}
            for name, side in (("knife", "right"), ("fork", "left")):
                pose = _body_pose(sim, name)
                a = alignment(pose, mat, side)
                diffs[name] = [round(a[i] - taught.demo_truth[name][i], 3) for i in range(3)]
                local = relative(mat, pose)
                on_mat &= (abs(local[0]) < PLACEMAT_SIZE[0] / 2 and abs(local[1]) < PLACEMAT_SIZE[1] / 2
                           and abs(local[2] - PLACEMAT_SIZE[2]) < 0.006)
                aligned[name] = [round(v, 2) for v in a]
            score = sum(abs(d[0]) + abs(d[1]) for d in diffs.values())
            if best is None or score < best[0]:
                best = (score, diffs, on_mat, aligned)
        _, diffs, on_mat, aligned = best
        for name, a in aligned.items():
            out[f"{name}_alignment"] = a
        out["differences"] = diffs
        out["on_placemat"] = bool(on_mat)
        close = all(abs(diffs[n][0]) < 20 and abs(diffs[n][1]) < 20 and abs(diffs[n][2]) < 5 for n in diffs)
        out["success"] = bool(on_mat and close and out["finished"])
    else:
        out.update(_pour_outcome(sim, taught, engaged))
        out["success"] = bool(out["finished"] and out["beads_in_cup_fraction"] >= TARGETS["beads"]
                              and out["bottle_upright_on_table"])
    return out


def _pour_outcome(sim, taught: Taught, engaged: dict) -> dict:
    from teachbot.hardware.scene import PLATFORM_TOP_Z

    cell = sim.workcell
    bottle = _body_pose(sim, "bottle")
    up = Rotation.from_quat(bottle[3:]).apply([0, 0, 1.0])
    out = {"beads_in_cup": cell.beads_in("cup"), "beads": len(cell.beads),
           "bottle_upright_on_table": bool(up[2] > 0.98 and abs(bottle[2] - PLATFORM_TOP_Z) < 0.01)}
    out["beads_in_cup_fraction"] = out["beads_in_cup"] / max(1, out["beads"])
    for key in ("grasp", "pour"):
        if key not in engaged or f"{key}_rel" not in taught.demo_truth:
            continue
        tool, gt, est = engaged[key]
        mm, deg = pose_difference(relative(gt, tool), taught.demo_truth[f"{key}_rel"])
        out[f"{key}_mm"], out[f"{key}_deg"] = round(mm, 3), round(deg, 3)
        mm, deg = pose_difference(relative(est, tool), taught.demo_truth[f"{key}_rel_est"])
        out[f"{key}_mm_vs_estimate"], out[f"{key}_deg_vs_estimate"] = round(mm, 3), round(deg, 3)
    return out


# --------------------------------------------------------------------------- benchmark


def _setups_wanted(args) -> list[int]:
    import os

    chosen = getattr(args, "setups", None) or os.environ.get("TEACHBOT_ADAPTATION_SETUPS")
    if getattr(args, "quick", False):
        return [QUICK_SETUP]
    if chosen:
        if isinstance(chosen, list):
            return list(chosen)
        from teachbot.errors import TeachbotError

        try:
            wanted = [int(v) for v in str(chosen).replace(",", " ").split()]
        except ValueError:
            wanted = []
        if not wanted or any(not 1 <= v <= 10 for v in wanted):
            raise TeachbotError(f"--setups takes setup numbers from 1 to 10, such as 1,3,7 (not '{chosen}').")
        return wanted
    return list(range(1, 11))


def _mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def practise_setups(taught: Taught, setups: list[int], label: str) -> list[dict]:
    """Perform ``taught`` on each of ``setups`` (Scheme II), one run record per setup, timed and logged."""
    runs = []
    for setup in setups:
        t0 = time.perf_counter()
        run = run_setup(taught, setup, "II")
        run["wall_s"] = round(time.perf_counter() - t0, 1)
        print(f"{label} setup {setup}: {'success' if run['success'] else 'FAILED'} "
              f"({run.get('problem', '')}) {run['wall_s']} s", file=sys.stderr)
        runs.append(run)
    return runs


def mean_alignment_differences(runs: list[dict]) -> tuple[float | None, float | None]:
    """Mean |alignment difference| of Lay out Table runs: (mm over x and y, degrees over yaw)."""
    mm = [abs(v) for r in runs if "differences" in r for d in r["differences"].values() for v in d[:2]]
    deg = [abs(d[2]) for r in runs if "differences" in r for d in r["differences"].values()]
    return _mean(mm), _mean(deg)


def _task_bench(task: str, setups: list[int], scheme_one: int, seed: int, any_order: bool = False) -> dict:
    import tempfile

    started = time.perf_counter()
    label = f"{task}{' (any order)' if any_order else ''}"
    print(f"adaptation: {label}: teaching it through the dialogue ...", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="teachbot-adaptation-") as tmp:
        taught = teach(task, seed, Path(tmp), any_order=any_order)
        try:
            own = run_setup(taught, None)  # the demonstration's own setup: full speed is the taught speed
            runs = practise_setups(taught, setups, f"adaptation: {label}")
            scheme_runs = []
            if scheme_one in setups and not any_order:
                run = run_setup(taught, scheme_one, "I")
                print(f"adaptation: {label} setup {scheme_one}, Scheme I: "
                      f"{'success' if run['success'] else 'FAILED'}", file=sys.stderr)
                scheme_runs.append(run)
        finally:
            taught.manager.close()
    demo_s = taught.record["samples"]["t"][-1]
    out = {"setups": len(runs), "successes": sum(1 for r in runs if r["success"]),
           "executed_flips": sum(int(r.get("executed_flips") or 0) for r in runs),
           "path_flips_replanned": sum(int(r.get("path_flips") or 0) for r in runs),
           "mean_execution_s": _mean([r.get("execution_s") for r in runs]),
           "mean_path_length_m": _mean([r.get("path_length_m") for r in runs]),
           "critical_speed_correlation": _mean([(r.get("speed_agreement") or {}).get("correlation") for r in runs]),
           "critical_speed_relative_error": _mean([(r.get("speed_agreement") or {}).get("mean_relative_error")
                                                   for r in runs]),
           "demonstration_s": demo_s,
           "demonstration_setup": {k: own.get(k) for k in ("success", "execution_s", "path_length_m", "problem")},
           "demonstration_setup_time_ratio": (own["execution_s"] / demo_s) if own.get("execution_s") else None,
           "reordered_setups": [r["setup"] for r in runs if r.get("order")],
           "per_setup": runs, "scheme_I": scheme_runs, "seconds": round(time.perf_counter() - started, 1)}
    if task == "lay_out_table":
        out["mean_abs_mm"], out["mean_abs_deg"] = mean_alignment_differences(runs)
        out["taught_alignment"] = {k: [round(v, 2) for v in taught.demo_truth[k]] for k in ("knife", "fork")}
    else:
        for key in ("grasp_mm", "grasp_deg", "pour_mm", "pour_deg", "grasp_mm_vs_estimate", "grasp_deg_vs_estimate",
                    "pour_mm_vs_estimate", "pour_deg_vs_estimate"):
            out[key] = _mean([r.get(key) for r in runs])
        total = sum(int(r.get("beads") or 0) for r in runs)
        out["beads_in_cup_fraction"] = (sum(int(r.get("beads_in_cup") or 0) for r in runs) / total) if total else 0.0
        out["demonstration_beads_in_cup_fraction"] = (taught.demo_truth["beads_in_cup"]
                                                      / max(1, taught.demo_truth["beads"]))
    return out


def measure(args) -> dict:
    setups = _setups_wanted(args)
    seed = int(getattr(args, "seed", 0) or 0)
    jobs = [("lay_out_table", setups, 7, seed, False), ("pour_liquid", setups, 8, seed, False),
            ("lay_out_table", setups, 7, seed, True)]
    if getattr(args, "serial", False):
        results = [_task_bench(*job) for job in jobs]
    else:  # the tasks in two processes (one simulator each): the machine has two cores
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
            results = list(pool.map(_task_bench_job, jobs))
    return {"lay_out_table": results[0], "pour_liquid": results[1], "lay_out_table_any_order": results[2],
            "vision_noise": True, "setups_run": setups,
            "path": "taught and performed through the dialogue: introduction, teleoperated demonstration, learning, "
                    "'please perform the task … for me' on each setup"}


def _task_bench_job(job) -> dict:
    return _task_bench(*job)


def _fmt(v, spec: str = ".2f") -> str:
    return "n/a" if v is None else format(v, spec)


def report(result: dict) -> str:
    lay, pour = result["lay_out_table"], result["pour_liquid"]
    lines = [
        "adaptation to new setups (vision noise on; Scheme II; reference: Table 6-1 and §6.3):",
        f"  Lay out Table: {lay['successes']}/{lay['setups']} setups succeeded          (reference 10/10; target 10/10)",
        (f"    mean |alignment difference| {_fmt(lay['mean_abs_mm'])} mm, {_fmt(lay['mean_abs_deg'])} deg"
        f"   (reference 4.4 mm, 1.25 deg; target <= 2 mm, <= 0.5 deg)"),
        f"    taught alignment (knife, fork) {lay.get('taught_alignment')}",
        (f"    flips executed {lay['executed_flips']} (target 0), mean execution {_fmt(lay['mean_execution_s'], '.1f')} s"
        f" (demonstration {_fmt(lay['demonstration_s'], '.1f')} s), mean path {_fmt(lay['mean_path_length_m'])} m"),
        (f"    on the demonstration's own setup: {_fmt(lay['demonstration_setup']['execution_s'], '.1f')} s, "
         f"{_fmt(lay['demonstration_setup_time_ratio'])} x the demonstration (target <= 1.2)"),
        (f"    critical-episode speed vs taught: correlation {_fmt(lay['critical_speed_correlation'])}, "
        f"median relative error {_fmt(lay['critical_speed_relative_error'])}"),
    ]
    for r in lay["per_setup"] + [dict(r, setup=f"{r['setup']} (Scheme I)") for r in lay["scheme_I"]]:
        d = r.get("differences", {})
        lines.append(f"    setup {r['setup']}: {'ok  ' if r['success'] else 'FAIL'} knife {d.get('knife')} fork "
                     f"{d.get('fork')} flips {r.get('executed_flips')} {r.get('problem') or ''}")
    anyo = result.get("lay_out_table_any_order")
    if anyo:
        lines += [
            (f"  Lay out Table, steps confirmed doable in any order: {anyo['successes']}/{anyo['setups']}, "
             f"{_fmt(anyo['mean_abs_mm'])} mm, {_fmt(anyo['mean_abs_deg'])} deg, mean path "
             f"{_fmt(anyo['mean_path_length_m'])} m, reordered in setups {anyo['reordered_setups']} "
             "(target: as the taught order)")]
    lines += [
        f"  Pour Liquid: {pour['successes']}/{pour['setups']} setups succeeded            (reference 10/10; target 10/10)",
        (f"    grasp pose vs learned {_fmt(pour['grasp_mm'])} mm, {_fmt(pour['grasp_deg'])} deg; pour pose "
        f"{_fmt(pour['pour_mm'])} mm, {_fmt(pour['pour_deg'])} deg   (ground truth; reference < 0.26 mm, 0.05 deg)"),
        (f"    against the vision's estimates (the reference's measure): grasp {_fmt(pour['grasp_mm_vs_estimate'])} mm, "
        f"{_fmt(pour['grasp_deg_vs_estimate'])} deg; pour {_fmt(pour['pour_mm_vs_estimate'])} mm, "
        f"{_fmt(pour['pour_deg_vs_estimate'])} deg"),
        (f"    beads in the cup {pour['beads_in_cup_fraction'] * 100:.0f} %   (demonstration "
        f"{pour['demonstration_beads_in_cup_fraction'] * 100:.0f} %; reference: some beads; target >= 80 %)"),
        f"    flips executed {pour['executed_flips']} (reference: forearm flips in setups 7 and 10; target 0)",
        (f"    mean execution {_fmt(pour['mean_execution_s'], '.1f')} s (demonstration {_fmt(pour['demonstration_s'], '.1f')}"
         f" s); on the demonstration's own setup {_fmt(pour['demonstration_setup_time_ratio'])} x (target <= 1.2)"),
    ]
    for r in pour["per_setup"] + [dict(r, setup=f"{r['setup']} (Scheme I)") for r in pour["scheme_I"]]:
        lines.append(f"    setup {r['setup']}: {'ok  ' if r['success'] else 'FAIL'} beads {r.get('beads_in_cup')}"
                     f" grasp {r.get('grasp_mm')} mm pour {r.get('pour_mm')} mm flips {r.get('executed_flips')} "
                     f"{r.get('problem') or ''}")
    return "\n".join(lines)
