"""`teachbot bench reuse`: teach once, reuse (issue 20).

Two ways to the same task, each taught through the program's own path (the scripted teacher of
``bench dialogue`` answering the introduction, a scripted hand streamed into the teleoperation
agent for the demonstration, learning, "please perform the task … for me" on the setups):

* **reused**: "lay out knife" (pick up knife, place knife onto placemat) is taught and learned
  first; then "lay out table" (the issue's "lay out knife and fork": lay out knife, lay out fork)
  is introduced, and the teacher says yes when the robot offers what it learned of lay out
  knife; in the demonstration the teacher says "you do lay out knife", the robot performs it
  itself inside the recording, and the teacher demonstrates only the fork part;
* **fresh**: "lay out table" with the same structure, taught from nothing on a new knowledge base.

Measured: the teacher's responses in the introduction, the demonstration's seconds (the
teacher's hand time, and the whole recording), and successes and alignment of each learned task
on the 10 Lay out Table setups (the reference's Table 5-1) judged on the simulator's ground
truth, as ``bench adaptation`` judges them. Targets (issue 20): the reused introduction ≤ 60 %
of the fresh one's responses, the demonstration ≤ 60 % of its time, 10/10 with ≤ 2 mm, ≤ 0.5°.

The re-anchored case: lay out fork is taken as a start from lay out knife (its steps with the fork, the
learned part re-anchored on the fork, the old demonstration as prior evidence). ``prior_effect`` learns
the kept recording again without the teacher's cues, with and without the priors, and reports each
cued boundary's error against the hand plan (two learner runs, no simulation). ``whole_prior_effect`` does
the same with the fresh way's recording, where the teacher demonstrated everything, and the reused way's
priors (lay out knife reused, lay out fork re-anchored): the reference's approach 2.

Independent sources: the outcome is physics (where the simulator's blocks lie), not the program's
estimates; the teaching material is our own scripted teacher and scripted hand (shaped by us, as
in ``bench adaptation``), the same for both ways.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from teachbot.bench.adaptation import (QUICK_SETUP, Taught, _lay_out_table_plan, _say, _truth_after_demo,
                                       mean_alignment_differences, practise_setups)

KNIFE = {"name": "lay out knife", "children": [{"name": "pick up knife", "hand_actions": ["close"]},
                                                {"name": "place knife onto placemat", "hand_actions": ["open"]}]}
FORK = {"name": "lay out fork", "children": [{"name": "pick up fork", "hand_actions": ["close"]},
                                              {"name": "place fork onto placemat", "hand_actions": ["open"]}]}
TABLE = {"name": "lay out table", "children": [KNIFE, FORK]}
TARGETS = {"responses_ratio": 0.6, "demonstration_ratio": 0.6, "successes": 10, "mean_abs_mm": 2.0,
           "mean_abs_deg": 0.5}
SEED = 0
#: the subtasks the teacher lets the robot give the steps of a learned one with another object
ANALOGOUS = ("lay out fork",)
HOLD_S = 2.0  # the teacher's hand holds still this long before the fork part (the arm comes back to it)


class _Teacher:
    """The scripted teacher of ``bench dialogue``, who also says yes when the robot offers to reuse the
    subtasks named in ``reuse`` or to give those in ``analogous`` the steps of a learned one with
    another object (and so is asked nothing about what lies below them); no to any other offer."""

    def __init__(self, structure: dict, reuse: tuple[str, ...] = (), analogous: tuple[str, ...] = ()) -> None:
        from teachbot.bench.dialogue import ScriptedTeacher

        taken = reuse + analogous

        def pruned(node: dict) -> dict:
            if node["name"] in taken:
                return {"name": node["name"], "hand_actions": []}
            return {**node, **({"children": [pruned(c) for c in node["children"]]} if "children" in node else {})}

        self.reuse, self.analogous = reuse, analogous
        self.inner = ScriptedTeacher(pruned(structure))
        self.offers = 0

    def answer(self, said: list[str]) -> str:
        last = (said[-1] if said else "").lower()
        if "shall i use what i learned" in last:
            self.offers += 1
            return "yes" if any(f"learned {name} before" in last for name in self.reuse) else "no"
        if "have the same steps" in last:
            self.offers += 1
            return "yes" if any(f"shall {name} have" in last for name in self.analogous) else "no"
        return self.inner.answer(said)


def _introduce(manager, structure: dict, reuse: tuple[str, ...] = (), analogous: tuple[str, ...] = ()) -> int:
    """Answer the introduction; the teacher's responses in it (the session's count)."""
    for line in ("I would like to teach you a task",):
        reply = _say(manager, line)
    if any("do you want to continue this teaching" in u.lower() for u in reply):
        reply = _say(manager, "no")
    reply = _say(manager, "it is ready")
    reply = _say(manager, "no")  # no test of the background knowledge
    if manager.current != "introduction":
        raise RuntimeError(f"the introduction did not start: {' | '.join(reply)}")
    start = manager.ctx.session.responses
    teacher = _Teacher(structure, reuse, analogous)
    for _ in range(400):
        if manager.current != "introduction":
            break
        reply = _say(manager, teacher.answer(reply))
    responses = manager.ctx.session.responses - start
    for _ in range(3):
        if manager.current == "demonstration":
            break
        _say(manager, "go to the next teaching and learning stage")
    if manager.current != "demonstration":
        raise RuntimeError(f"the introduction did not lead to the demonstration ({manager.current})")
    return responses


def _stream(manager, robot, workdir: Path, name: str, plan, cues) -> None:
    """Stream a scripted hand (``plan``) into the teleoperation agent, saying the cues when due."""
    from teachbot.hardware.teleoperation import write_csv
    from teachbot.hardware.trajectories import waypoint_stream
    from teachbot.hardware.scene import load_scene

    scene = load_scene("lay_out_table_demo")
    hand = workdir / f"{name}.csv"
    write_csv(hand, waypoint_stream(scene.robot_start, plan))
    said = manager.teleop(hand)
    sim = robot.sim
    teleop = sim.teleop
    if not teleop.following:
        raise RuntimeError(f"the teleoperation did not start: {said}")
    for t, text in sorted(cues):
        while teleop.stream_time() < t:
            sim.workcell.step_period()
        _say(manager, text)
    while not teleop.stream_finished():
        sim.workcell.step_period()


def _demonstrate(manager, robot, workdir: Path, items: tuple[str, ...], robot_does: str | None = None) -> dict:
    """The demonstration through the dialogue: explore, follow, (the robot's part,) the scripted hand,
    stop, keep it, learn (no to any proposal). Returns the kept record."""
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.trajectories import hold

    scene = load_scene("lay_out_table_demo")
    _say(manager, "it is ready")
    said = _say(manager, "teleoperation system follow me")
    sim = robot.sim
    if robot_does:
        still = [hold(scene.robot_start, 1.0, 0)]
        from teachbot.hardware.teleoperation import write_csv
        from teachbot.hardware.trajectories import waypoint_stream

        path = workdir / "still.csv"
        write_csv(path, waypoint_stream(scene.robot_start, still))
        said += manager.teleop(path)
        said += _say(manager, f"you do {robot_does}")
        deadline = sim.workcell.time + 120.0
        while manager.ctx.memory.robot_part is not None and sim.workcell.time < deadline:
            sim.workcell.advance(0.2)
            said += manager.poll().utterances
        if manager.ctx.memory.robot_part is not None or not any("i have done" in u.lower() for u in said):
            raise RuntimeError(f"the robot did not do {robot_does}: {' | '.join(said)}")
    plan, cues, _ = _lay_out_table_plan(scene, items)
    if robot_does:  # the hand holds still while the arm comes back to it; every cue is a "next step"
        plan = [hold(scene.robot_start, HOLD_S, 0), *plan]
        cues = [(t + HOLD_S, "next step") for t, _ in cues]
    _stream(manager, robot, workdir, "-".join(items), plan, cues)
    sim.workcell.advance(0.4)
    _say(manager, "teleoperation system stop following me")
    record = sim.teleop.recording()
    truth = _truth_after_demo(sim, "lay_out_table", record) if "fork" in items else None
    said = _say(manager, "yes I am")
    for _ in range(5):
        if manager.current != "learning":
            break
        said += _say(manager, "no")
    if manager.current != "practice":
        raise RuntimeError(f"learning failed: {' | '.join(said)}")
    record = dict(record, truth=truth, learning_said=said)
    return record


def _teacher_seconds(record: dict) -> float:
    """The recording's seconds less the robot's own parts (``performed`` start to end)."""
    t = record["samples"]["t"]
    total = float(t[-1]) if t else 0.0
    start = None
    robot = 0.0
    for ev in record.get("events", []):
        if ev.get("kind") == "performed" and ev.get("action") == "start":
            start = float(ev["t"])
        elif ev.get("kind") == "performed" and ev.get("action") == "end" and start is not None:
            robot += float(ev["t"]) - start
            start = None
    return total - robot


def _prior_effect(manager, record: dict, priors=None) -> dict:
    """What the priors change in the partition of ``record``, the kept recording of the task the session
    ``manager`` taught: it is learned again without the teacher's cues, with the priors (``priors``, or
    else the task's own: its reused and re-anchored subtasks') and without, against the hand plan (each
    step of the scripted hand began 0.3 s before the teacher's cue for it; the independent source).
    Reports the error of each boundary the teacher cued, in seconds. Two more runs of the learner on
    the recording: no simulation."""
    from teachbot.learning.demonstration import demonstration_from_dict
    from teachbot.learning.learner import Learner
    from teachbot.stages.reuse import ANCHORED_KIND, reused_parts, task_priors
    from teachbot.stages.structure import task_structure

    kb, task_id = manager.kb, manager.ctx.task_id
    teacher = [float(e["t"]) for e in record["events"] if e.get("kind") == "cue" and e.get("by") != "robot"
               and "first" not in str(e.get("text", "")).lower()]
    quiet = dict(record, events=[e for e in record["events"] if not (e.get("kind") == "cue" and e.get("by") != "robot")])
    task = task_structure(kb.task(task_id).root)
    priors = task_priors(kb, task_id) if priors is None else priors
    out: dict = {"anchored": [{"name": p.name, "from": p.source_node, "object": p.old_object}
                              for p in reused_parts(kb, task_id, ANCHORED_KIND)],
                 "priors": [{"on": list(p.primitives), "from": p.source, "durations_s": [round(d, 3) for d in p.durations_s],
                             "episodes": list(p.episodes)} for p in priors],
                 "plan_boundaries_s": [round(t - 0.3, 3) for t in teacher],
                 "source": "the kept recording without the teacher's cues, learned again; truth: the hand plan's "
                           "step starts (0.3 s before each cue the scripted teacher said)"}
    for label, use in (("with_prior", priors), ("without_prior", [])):
        result = Learner(generalize=False).learn(demonstration_from_dict(quiet), task, priors=use)
        ends = [s.end for s in result.spans[:-1]]
        errors = [min(abs(e - (t - 0.3)) for e in ends) if ends else None for t in teacher]
        out[label] = {"success": bool(result.success), "boundary_errors_s": [None if e is None else round(e, 3)
                                                                            for e in errors],
                      "max_error_s": round(max(errors), 3) if errors and None not in errors else None}
    return out


def _taught(manager, robot, record: dict) -> Taught:
    from teachbot.execution.learned import load_learned

    est = {o["name"]: tuple(o["pose"]) for o in record["objects"] if o.get("name")}
    learned = load_learned(manager.kb, manager.ctx.task_id)
    return Taught("lay_out_table", TABLE["name"], manager, robot, learned, record, record["truth"], est)


def _practise(taught: Taught, setups: list[int], label: str) -> dict:
    runs = practise_setups(taught, setups, f"reuse: {label}")
    mm, deg = mean_alignment_differences(runs)
    return {"setups": len(runs), "successes": sum(1 for r in runs if r["success"]), "mean_abs_mm": mm,
            "mean_abs_deg": deg, "per_setup": runs}


def _manager(workdir: Path, robot=None):
    """A session on the knowledge base in ``workdir`` (a new dialogue, as a teacher who comes back another
    day: its confirmation policy starts afresh), with ``robot`` or a new simulated workcell."""
    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.robot_side import RobotSide

    robot = robot or RobotSide("lay_out_table_demo", vision_noise=True, seed=SEED)
    manager = build_manager(open_knowledge_base(workdir / "kb.sqlite"), {}, robot=robot)
    _say(manager, "hi robot")
    return manager, robot


def _reused(setups: list[int]) -> dict:
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="teachbot-reuse-") as tmp:
        work = Path(tmp)
        manager, robot = _manager(work)
        try:
            print("reuse: teaching lay out knife ...", file=sys.stderr)
            knife_responses = _introduce(manager, KNIFE)
            knife_record = _demonstrate(manager, robot, work, ("knife",))
            manager.kb.close()  # the first session ends; the next teaching is a session of its own
            manager, _ = _manager(work, robot)
            manager.set_option("scene", "lay_out_table_demo")
            print("reuse: teaching lay out table, reusing lay out knife ...", file=sys.stderr)
            responses = _introduce(manager, TABLE, reuse=("lay out knife",), analogous=ANALOGOUS)
            record = _demonstrate(manager, robot, work, ("fork",), robot_does="lay out knife")
            out = {"first_task": {"name": KNIFE["name"], "responses": knife_responses,
                                  "demonstration_s": knife_record["samples"]["t"][-1]},
                   "responses": responses, "demonstration_s": _teacher_seconds(record),
                   "recording_s": float(record["samples"]["t"][-1]),
                   "performed_events": [e for e in record["events"] if e.get("kind") == "performed"],
                   "robot_cues": sum(1 for e in record["events"] if e.get("kind") == "cue" and e.get("by") == "robot"),
                   "learning_said": record["learning_said"], "prior_effect": _prior_effect(manager, record)}
            from teachbot.stages.reuse import task_priors

            priors = task_priors(manager.kb, manager.ctx.task_id)
            out.update(_practise(_taught(manager, robot, record), setups, "reused"))
        finally:
            manager.close()
    out["seconds"] = round(time.perf_counter() - started, 1)
    return out, priors


def _fresh(setups: list[int], priors=()) -> dict:
    """Lay out table taught from nothing; ``priors`` (the reused way's) are also tried on its recording,
    where the teacher demonstrated everything (the reference's approach 2, ``whole_prior_effect``)."""
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="teachbot-reuse-fresh-") as tmp:
        work = Path(tmp)
        manager, robot = _manager(work)
        try:
            print("reuse: teaching lay out table from nothing ...", file=sys.stderr)
            responses = _introduce(manager, TABLE)
            record = _demonstrate(manager, robot, work, ("knife", "fork"))
            out = {"responses": responses, "demonstration_s": _teacher_seconds(record),
                   "recording_s": float(record["samples"]["t"][-1]),
                   "whole_prior_effect": _prior_effect(manager, record, list(priors))}
            out.update(_practise(_taught(manager, robot, record), setups, "fresh"))
        finally:
            manager.close()
    out["seconds"] = round(time.perf_counter() - started, 1)
    return out


def measure(args) -> dict:
    setups = [QUICK_SETUP] if getattr(args, "quick", False) else list(range(1, 11))
    reused, priors = _reused(setups)
    fresh = _fresh(setups, priors)
    ratio = lambda a, b: (a / b) if b else None  # noqa: E731
    result = {
        "setups_run": setups, "reused": reused, "fresh": fresh,
        "responses_ratio": ratio(reused["responses"], fresh["responses"]),
        "demonstration_ratio": ratio(reused["demonstration_s"], fresh["demonstration_s"]),
        "targets": TARGETS,
        "path": "both taught through the dialogue (scripted teacher, scripted hand streamed into the teleoperation), "
                "learned, and performed with 'please perform the task … for me' on each setup; outcomes are the "
                "simulator's ground truth",
    }
    result["met"] = {
        "responses": result["responses_ratio"] is not None and result["responses_ratio"] <= TARGETS["responses_ratio"],
        "demonstration": (result["demonstration_ratio"] is not None
                          and result["demonstration_ratio"] <= TARGETS["demonstration_ratio"]),
        "successes": reused["successes"] == len(setups),
        "alignment": (reused["mean_abs_mm"] is not None and reused["mean_abs_mm"] <= TARGETS["mean_abs_mm"]
                      and reused["mean_abs_deg"] <= TARGETS["mean_abs_deg"]),
    }
    json.dumps(result)
    return result


def _fmt(v, spec: str = ".2f") -> str:
    return "n/a" if v is None else format(v, spec)


def report(result: dict) -> str:
    r, f = result["reused"], result["fresh"]
    met = result["met"]
    yes = lambda ok: "met" if ok else "NOT met"  # noqa: E731
    return "\n".join([
        "teach once, reuse (issue 20): lay out table with lay out knife reused, against taught from nothing",
        f"  introduction responses: reused {r['responses']}, fresh {f['responses']} "
        f"(ratio {_fmt(result['responses_ratio'])}; target <= 0.60: {yes(met['responses'])})",
        f"  demonstration (teacher's hand) s: reused {_fmt(r['demonstration_s'], '.1f')} "
        f"(recording {_fmt(r['recording_s'], '.1f')} with the robot's own part), fresh {_fmt(f['demonstration_s'], '.1f')} "
        f"(ratio {_fmt(result['demonstration_ratio'])}; target <= 0.60: {yes(met['demonstration'])})",
        f"  setups: reused {r['successes']}/{r['setups']}, fresh {f['successes']}/{f['setups']} "
        f"(target all: {yes(met['successes'])})",
        f"  mean |alignment difference|: reused {_fmt(r['mean_abs_mm'])} mm, {_fmt(r['mean_abs_deg'])} deg; fresh "
        f"{_fmt(f['mean_abs_mm'])} mm, {_fmt(f['mean_abs_deg'])} deg (target <= 2 mm, <= 0.5 deg: "
        f"{yes(met['alignment'])})",
        f"  first task ({r['first_task']['name']}): {r['first_task']['responses']} responses, "
        f"{_fmt(r['first_task']['demonstration_s'], '.1f')} s of demonstration",
        _prior_line(r.get("prior_effect")),
        _prior_line(f.get("whole_prior_effect"), "the fresh recording (everything by hand) with the reused way's priors"),
        "  ground truth: the simulator's blocks; teaching material: our scripted teacher and hand",
    ])


def _prior_line(effect: dict | None, what: str | None = None) -> str:
    if not effect:
        return "  prior evidence: none"
    w, wo = effect["with_prior"], effect["without_prior"]
    names = ", ".join(f"{a['name']} from {a['from']}" for a in effect["anchored"]) or "none"
    return (f"  {what or f're-anchored ({names})'}; recording without the teacher's cues, largest boundary error vs the hand "
            f"plan: with the priors {_fmt(w['max_error_s'])} s ({'learned' if w['success'] else 'NOT learned'}), "
            f"without {_fmt(wo['max_error_s'])} s ({'learned' if wo['success'] else 'NOT learned'})")
