"""Recording one teleoperated demonstration, and the corpus the benchmark runs.

:func:`record_teleoperated` does what a real teaching's demonstration stage does: the
workcell is laid out, the vision agent explores it ("it is ready", ``sim.vision.explore``
then ``teleop.set_objects``, as :meth:`teachbot.robot_side.RobotSide.explore`), the
teacher says "teleoperation system follow me", demonstrates with cues and pour commands
(``teleop.add_event``, ``teleop.start_pour``/``stop_pour``, as
:mod:`teachbot.stages.demonstration`) and says "teleoperation system stop following me";
the record is the Teleoperation Agent's own ``teachbot-demonstration/1`` recording.
Added to it, for benchmarks only (the learner must read neither)::

    "ground_truth": {
      "source": "teleoperated",
      "primitives": [{"name", "start", "end"}, ...],   # in task order, contiguous, covering
                                                       # the record (first start = t[0], last end = t[-1])
      "zones": [{"after": i, "start": t0, "end": t1}, ...],  # one per boundary i | i+1; the
                                                       # boundary primitives[i]["end"] is the zone's end
      "physics_events": [{"t", "kind", "object"}, ...],  # contacts and derived instants (audit)
      "episodes": [{"object", "instants": {...}, "zones": {"phase->phase": [t0, t1]}}, ...]
    }
    "operator": {"params", "plan", "cross_check", "notes", "refusals", ...}   # audit only

Ground truth comes from physics (:mod:`.physics`), never from the operator's plan; the
``operator`` entry holds the plan and how it compares with the physical truth.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from teachbot.bench.teleoperated.names import (
    Kind,
    claim_phases,
    primitives_of,
    read_name,
)
from teachbot.bench.teleoperated.operator import (
    DemonstrationFailed,
    Operator,
    OperatorParams,
)
from teachbot.bench.teleoperated.physics import PhysicsWatcher, ground_truth

CUE_WINDOW = (-0.5, 1.5)  # s around the new primitive's motion onset (the brief's contract)


def _grammar_filter():
    """Whether the demonstration stage's grammar hears ``text`` as a segmentation cue."""
    from teachbot import intents
    from teachbot.grammar import Grammar

    grammar = Grammar()
    return lambda text: isinstance(grammar.parse(text, "demonstration"), intents.SegmentationCue)


def _scene_names(scene) -> set[str]:
    names = set()
    for o in scene.objects:
        if o.name:
            names.add(o.name)
        names.add(o.model)
    return names


def _cross_check(gt: dict, operator: Operator, readings) -> dict[str, Any]:
    """How the operator's plan compares with the physical ground truth."""
    zones = {z["after"]: (z["start"], z["end"]) for z in gt["zones"]}
    planned: dict[int, float] = {}
    for step in operator.plan:
        i = step["boundary_after"]
        if i is not None and i not in planned:
            planned[i] = step["onset"]
    rows, misses = [], []
    for i, (a, b) in sorted(zones.items()):
        if i not in planned:
            continue
        onset = planned[i]
        off = 0.0 if a <= onset <= b else min(abs(onset - a), abs(onset - b))
        rows.append(off)
        if off > 0.5:
            misses.append({"after": i, "planned": onset, "zone": [a, b]})
    cues = []
    for u in operator.said:
        if u.kind != "cue":
            continue
        entry = {"t": round(u.t, 3), "text": u.text, "role": u.role, "meant_for": u.meant_for}
        if u.meant_for is not None and u.meant_for in zones:
            a, b = zones[u.meant_for]
            entry["in_window"] = bool(a + CUE_WINDOW[0] - 1e-6 <= u.t <= b + CUE_WINDOW[1] + 1e-6)
        cues.append(entry)
    return {
        "planned_boundaries": {str(k): v for k, v in sorted(planned.items())},
        "plan_in_zone": round(float(np.mean([r == 0.0 for r in rows])), 3) if rows else None,
        "plan_offset_median_s": round(float(np.median(rows)), 3) if rows else None,
        "plan_offset_max_s": round(float(np.max(rows)), 3) if rows else None,
        "plan_misses": misses,
        "cues": cues,
        "unheard_cues": [{"t": round(u.t, 3), "text": u.text, "role": u.role} for u in operator.unheard],
        "fallback_names": [r.name for r in readings if r.parsed_by == "fallback"],
    }


def record_teleoperated(task: dict, scene: str, seed: int, *, rate_hz: float = 50.0, beads: int = 0,
                        overrides: Mapping[str, Any] | None = None, hear_through_grammar: bool = False,
                        gui: bool = False, on_ready: Callable[[Any], None] | None = None,
                        on_done: Callable[[Any], None] | None = None) -> dict:
    """A ``teachbot-demonstration/1`` record of ``task`` (a ``teachbot-task/1`` dict) demonstrated
    by the scripted operator in ``scene`` (a scene name or file), with physical ground truth.

    ``seed`` draws the teacher (:meth:`OperatorParams.draw`) and every choice it makes, and
    the vision noise of the exploration. ``rate_hz`` is the recorder's rate (at most the
    control rate, 50 Hz). ``beads`` fills the bottle (0: none, which keeps a pour fast; the
    physical pour is the same motion). ``overrides`` replaces drawn parameters, e.g.
    ``{"regrasp_prob": 1.0}``. With ``hear_through_grammar`` a cue the demonstration stage's
    grammar does not hear as a cue ("now", "okay next" today) is dropped, as a real teaching
    would drop it; by default every cue the teacher says is recorded. ``on_ready(sim)`` runs
    after the exploration, before "follow me", and ``on_done(sim)`` after "stop following me",
    before the simulator closes (tests use them to measure the world independently).

    Raises ValueError when the structure cannot be demonstrated in the scene (an object or
    target missing, names that do not describe a pick-and-place sequence), and
    :class:`~.operator.DemonstrationFailed` when the demonstration failed physically.
    """
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.simulation import Simulation
    from teachbot.hardware.vision import seed_features

    if not isinstance(task, dict) or not isinstance(task.get("name"), str):
        raise ValueError("the task structure must be a teachbot-task/1 object with a name")
    readings = [read_name(n, h) for n, h in primitives_of(task)]
    claims = claim_phases(readings)
    layout = load_scene(scene)
    present = _scene_names(layout)
    for e in claims.engagements:
        for what in (e.obj, e.place_on, e.pour_into):
            if what is not None and what not in present:
                raise ValueError(f"the scene {scene} has no {what}")
    streams = np.random.SeedSequence([int(seed), 14]).spawn(2)
    params = OperatorParams.draw(np.random.default_rng(streams[0])).with_overrides(dict(overrides or {}))
    sim = Simulation.start(layout, gui=gui, beads=int(beads), vision_noise=True, seed=int(seed))
    try:
        control_hz = 1.0 / sim.workcell.control_period
        if not 0.0 < float(rate_hz) <= control_hz + 1e-9:
            raise ValueError(f"rate_hz must be above 0 and at most the control rate ({control_hz:g} Hz)")
        sim.teleop.rate_hz = float(rate_hz)
        report = sim.vision.explore(seed_features())  # "it is ready"
        sim.teleop.set_objects(report.objects)
        if on_ready is not None:
            on_ready(sim)
        watcher = PhysicsWatcher(sim)
        operator = Operator(sim, claims, params, np.random.default_rng(streams[1]), watcher,
                            cue_filter=_grammar_filter() if hear_through_grammar else None)
        operator.run()
        if on_done is not None:
            on_done(sim)
        record = copy.deepcopy(sim.teleop.recording())
        if not record or len(record["samples"]["t"]) < 3:
            raise DemonstrationFailed("nothing was recorded")
        if sim.arm.violations:
            raise DemonstrationFailed(f"the arm broke a safety rule: {sim.arm.violations[0]}")
        t = record["samples"]["t"]
        gt = ground_truth(watcher, claims, float(t[0]), float(t[-1]))
        record["ground_truth"] = gt
        record["operator"] = {
            "note": "the scripted operator's parameters and plan: an audit, not ground truth",
            "seed": int(seed), "scene": str(scene), "task": task["name"],
            "params": params.to_dict(), "plan": operator.plan, "notes": operator.notes,
            "refusals": list(sim.teleop.refusals),
            "kinds": [r.kind.value for r in readings],
            "cross_check": _cross_check(gt, operator, readings),
        }
        return record
    finally:
        sim.close()


# ----------------------------------------------------------------------------- the corpus

_TASKS = Path(__file__).resolve().parents[2] / "data" / "tasks"


def _bundled(name: str) -> dict:
    return json.loads((_TASKS / f"{name}.json").read_text(encoding="utf-8"))


def _tree(name: str, groups) -> dict:
    return {"format": "teachbot-task/1", "name": name,
            "children": [{"name": g, "children": [{"name": n, "hand_actions": list(h)} for n, h in ps]}
                         for g, ps in groups]}


def lay_out_knife() -> dict:
    """The first half of the training video's Lay out Table (Appendix A.2): 2 primitives, the
    shortest demonstration (for ``--quick``)."""
    return {"format": "teachbot-task/1", "name": "lay out knife",
            "children": [{"name": "pick up knife", "hand_actions": ["close"]},
                         {"name": "place knife onto placemat", "hand_actions": ["open"]}]}


def make_table() -> dict:
    """Fig 6-16 of the reference: Subject 2's "Make Table" (6 primitives)."""
    return _tree("make table", [
        ("put knife", [("pick up knife", ["close"]), ("put knife onto placemat", ["open"])]),
        ("put fork", [("approach fork", []), ("pick fork", ["close"]), ("move fork to placemat", []),
                      ("put fork onto placemat", ["open"])]),
    ])


def layout_table_fine() -> dict:
    """Our own, in the manner of Subject 5's "Layout Table" (Fig 6-17: ten primitives, "move to
    spatula", "grab spatula", "move up spatula"), with Subject 2's "approach fork"/"pick fork":
    11 primitives."""
    return _tree("layout table", [
        ("lay out knife", [("move to knife", []), ("grab knife", ["close"]), ("move up knife", []),
                           ("move knife to placemat", []), ("move knife down to placemat", []),
                           ("release knife onto placemat", ["open"])]),
        ("lay out fork", [("approach fork", []), ("pick fork", ["close"]), ("lift fork", []),
                          ("carry fork to placemat", []), ("put fork onto placemat", ["open"])]),
    ])


def set_the_table() -> dict:
    """Our own: 8 primitives mixing the subjects' verbs ("pick", "raise", "bring", "lay")."""
    return _tree("set the table", [
        ("put knife", [("approach knife", []), ("pick knife", ["close"]), ("raise knife", []),
                       ("bring knife to placemat", []), ("set knife onto placemat", ["open"])]),
        ("put fork", [("pick up fork", ["close"]), ("move fork down to placemat", []),
                      ("lay fork on placemat", ["open"])]),
    ])


def serve_juice() -> dict:
    """Our own pour: 8 primitives, a pour named on its own."""
    return _tree("serve juice", [
        ("get bottle", [("approach bottle", []), ("grab bottle", ["close"]), ("lift bottle", [])]),
        ("pour juice", [("carry bottle to cup", []), ("pour bottle into cup", [])]),
        ("put back bottle", [("move bottle to table", []), ("move bottle down to table", []),
                             ("put bottle onto table", ["open"])]),
    ])


#: the thesis setups each structure is demonstrated in besides its demonstration setup
LAY_OUT_SETUPS = (1, 2, 3, 5, 8)
POUR_SETUPS = (1, 2, 4, 5, 9)


def teleoperated_corpus(quick: bool = False, seed0: int = 100) -> list[tuple[str, dict, str, int]]:
    """(label, task structure, scene, seed) of the teleoperated source's demonstrations.

    Both thesis tasks and the training video's structure as bundled in
    ``teachbot/data/tasks`` (the same files as ``shared/data/tasks``), Subject 2's "Make
    Table" (Fig 6-16) and three structures of our own with 8–11 primitives, each in its
    demonstration setup (two seeds) and five thesis setups: 49 demonstrations. ``quick``:
    two short ones (the knife half of Lay out Table, and Pour Liquid). ``seed0``: the
    demonstrations' seeds are seed0 + 1, seed0 + 2, … (the benchmark's development and
    held-out sets differ only in it)."""
    lay_out = [("lay_out_table", _bundled("lay_out_table")),
               ("lay_out_table_training_video", _bundled("lay_out_table_training_video")),
               ("make_table", make_table()), ("layout_table_fine", layout_table_fine()),
               ("set_the_table", set_the_table())]
    pour = [("pour_liquid", _bundled("pour_liquid")), ("serve_juice", serve_juice())]
    if quick:
        q = seed0 - 99
        return [(f"lay_out_knife@lay_out_table_demo#{q}", lay_out_knife(), "lay_out_table_demo", q),
                (f"pour_liquid@pour_liquid_demo#{q}", pour[0][1], "pour_liquid_demo", q)]
    out = []
    seed = seed0
    for label, tree in lay_out:
        for scene in ["lay_out_table_demo", "lay_out_table_demo"] + [f"lay_out_table_setup_{n}" for n in LAY_OUT_SETUPS]:
            seed += 1
            out.append((f"{label}@{scene}#{seed}", tree, scene, seed))
    for label, tree in pour:
        for scene in ["pour_liquid_demo", "pour_liquid_demo"] + [f"pour_liquid_setup_{n}" for n in POUR_SETUPS]:
            seed += 1
            out.append((f"{label}@{scene}#{seed}", tree, scene, seed))
    return out


__all__ = [
    "Kind",
    "lay_out_knife",
    "layout_table_fine",
    "make_table",
    "record_teleoperated",
    "serve_juice",
    "set_the_table",
    "teleoperated_corpus",
]
