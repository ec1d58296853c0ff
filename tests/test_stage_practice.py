"""Stage 6 against the real simulator, headless: practice runs, timely feedback, refinement, perform on request."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.app import build_manager, open_knowledge_base
from teachbot.dialogue.transcript import play_teacher_side
from teachbot.learning.storage import from_arrays
from teachbot.execution.learned import LEARNED_KIND, load_learned
from teachbot.execution.plan import any_order_groups, plan_run
from teachbot.stages.structure import task_structure

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIPT = ROOT / "transcripts" / "demonstration_lay_out_table.transcript"


def say(manager, text):
    return " | ".join(manager.handle_text(text).utterances)


@pytest.fixture(scope="module")
def learned_db(tmp_path_factory):
    """A knowledge base in which Lay out Table was demonstrated by teleoperation and learned."""
    db = tmp_path_factory.mktemp("practice") / "kb.sqlite"
    manager = build_manager(open_knowledge_base(db), {"scene": "lay_out_table_demo"})
    play_teacher_side(manager, TRANSCRIPT)
    while manager.current == "learning":  # confirm the proposed relationship
        manager.handle_text("yes")
    assert manager.current == "practice"
    manager.close()
    return db


def resumed(learned_db, tmp_path, scene="lay_out_table_demo"):
    """A new session on a copy of the knowledge base, resumed into the practice stage."""
    db = tmp_path / "kb.sqlite"
    if not db.exists():
        shutil.copy(learned_db, db)
    manager = build_manager(open_knowledge_base(db), {"scene": scene})
    say(manager, "hi robot")
    say(manager, "i would like to teach you a task")
    said = say(manager, "yes")
    assert manager.current == "practice", said
    return manager


def test_feedback_refines_the_running_path_and_survives_a_restart(learned_db, tmp_path):
    manager = resumed(learned_db, tmp_path)
    said = say(manager, "it is ready")
    assert "half the speed" in said and "Now: pick up knife." in said
    manager.wait("4")
    robot = manager.robot
    perf = robot.performer
    path, follower = perf.path, perf.follower
    ahead = int(follower.progress) + 5
    before = path.positions[ahead].copy()
    tool = Rotation.from_quat(path.quaternions[ahead])
    version = perf.path_version
    said = say(manager, "move more right")
    assert said == "Moving more right, 5 millimetres."
    # the path ahead moved 5 mm along the tool's −Y at once ...
    assert np.allclose(path.positions[ahead] - before, tool.apply([0.0, -0.005, 0.0]), atol=1e-6)
    assert perf.path_version == version + 1
    # ... and the very next control period commands from the refined path
    robot.sim.workcell.step_period()
    assert perf.applied_version == perf.path_version
    assert say(manager, "move more right") == "Moving more right, 7.5 millimetres."  # repeated: a bigger step
    assert say(manager, "move more left") == "Moving more left, 5 millimetres."  # against it: honoured, small
    said = say(manager, "the next segment should belong to pick up knife")
    assert said == "All right, that segment belongs to pick up knife now."
    said = say(manager, "stop")
    assert said.startswith("Stopped.") and "holding still" in said
    q = np.array(robot.sim.arm.commanded_joints())
    robot.sim.workcell.step_period()
    assert np.allclose(robot.sim.arm.commanded_joints(), q)  # standing still from the next period on
    assert robot.sim.arm.violations == []
    said = say(manager, "it is ready")  # start afresh: the stopped run ends, its corrections saved whole
    assert "kept your four corrections" in said and "look at the setup again" in said
    task_id = manager.ctx.task_id
    run, = manager.kb.records(task_id, "task_run")  # the stopped run, kept with what was said in it
    said_in_run = [(e["kind"], e["text"]) for e in run["events"] if e["kind"] == "correction"]
    assert said_in_run == [("correction", "move more right"), ("correction", "move more right"),
                           ("correction", "move more left"),
                           ("correction", "the next segment should belong to pick up knife")]
    assert run["corrections"] == 4
    assert [p["name"] for p in run["primitives"]][:1] == ["pick up knife"]
    manager.close()

    # a new process: the three corrections were saved with the knowledge when the stopped run ended
    original_kb = open_knowledge_base(learned_db)
    base = from_arrays(*original_kb.load_array_with_meta(task_id, LEARNED_KIND))
    original_kb.close()
    manager = resumed(learned_db, tmp_path)
    stored = from_arrays(*manager.kb.load_array_with_meta(task_id, LEARNED_KIND))
    assert stored.refinements == base.refinements + 3
    assert [p.name for p in stored.primitives][:2] == ["pick up knife", "pick up knife"]  # the re-assigned segment
    h0 = base.engagement_samples[0]
    grasp_tool = Rotation.from_quat(base.generalization.quaternions[h0])
    shift = stored.generalization.positions[h0] - base.generalization.positions[h0]
    assert np.allclose(shift, grasp_tool.apply([0.0, -0.0075, 0.0]), atol=1e-4)  # 5 + 7.5 − 5 mm to the right
    far = base.engagement_samples[-1]
    assert np.allclose(stored.generalization.positions[far], base.generalization.positions[far])
    # the next run follows the refined knowledge
    assert "Now: pick up knife." in say(manager, "it is ready")
    run_path = manager.robot.performer.path
    k0 = run_path.engagements[0]
    found = {o["name"]: o["pose"] for o in manager.robot.performer.objects if o["name"]}
    plain = plan_run(base, found, run_path.positions[0].tolist() + run_path.quaternions[0].tolist()).path
    moved = run_path.positions[k0] - plain.positions[plain.engagements[0]]
    assert np.linalg.norm(moved) == pytest.approx(0.0075, abs=0.0015)
    manager.wait("3")
    assert say(manager, "move more up") == "Moving more up, 5 millimetres."
    manager.close()  # killed in the middle of the run: no stop, no end of the run

    manager = resumed(learned_db, tmp_path)
    assert from_arrays(*manager.kb.load_array_with_meta(task_id, LEARNED_KIND)).refinements == stored.refinements
    assert load_learned(manager.kb, task_id).refinements == stored.refinements + 1  # the confirmed correction
    manager.close()


def test_a_missing_object_is_named_and_the_robot_waits_for_the_setup(learned_db, tmp_path):
    scene = json.loads(json.dumps({"format": "teachbot-scene/1", "objects": [
        {"name": "table", "model": "platform", "pose": [0.58, 0.0, 0.0, 0, 0, 0, 1]},
        {"name": "knife", "model": "knife", "pose": [0.6, 0.186, 0.109, 0, 0, 0, 1]},
        {"name": "placemat", "model": "placemat", "pose": [0.536, -0.316, 0.109, 0, 0, 0.3746, 0.9272]}],
        "robot_start": [0.489, 0.0, 0.446, 0.0, 0.4226, 0.0, 0.9063]}))
    (tmp_path / "no_fork.json").write_text(json.dumps(scene))
    manager = resumed(learned_db, tmp_path, scene=str(tmp_path / "no_fork.json"))
    said = say(manager, "it is ready")
    assert "I cannot find the fork" in said and "it is ready" in said
    assert not manager.robot.performer.running
    assert say(manager, "move more left").startswith("I am not moving a task")
    manager.set_option("scene", "lay_out_table_demo")  # the teacher puts the fork back
    assert "half the speed" in say(manager, "it is ready")
    say(manager, "stop")
    manager.close()


def test_any_order_children_go_in_the_order_the_setup_favours(learned_db, tmp_path):
    manager = resumed(learned_db, tmp_path)
    task = load_learned(manager.kb, manager.ctx.task_id)
    root = manager.kb.task(manager.ctx.task_id).root
    relationships = {n.name: n.relationship for n in root.walk() if not n.is_primitive}
    groups = any_order_groups(task, relationships, task_structure(root))
    assert len(groups) == 1 and len(groups[0]) == 2  # lay out knife, lay out fork
    record = manager.kb.demonstrations(manager.ctx.task_id)[-1]
    demo = {o["name"]: o["pose"] for o in record["objects"] if o["name"]}
    start = record["robot_start"]
    taught = plan_run(task, demo, start, groups=groups).path
    assert list(taught.source) == list(range(task.n))  # the demonstration setup keeps the taught order
    far = dict(demo)
    far["fork"] = [0.45, 0.05, 0.109, 0, 0, 0, 1]  # the fork right by the robot
    far["knife"] = [0.45, -0.60, 0.109, 0, 0, 0, 1]  # the knife beyond the placemat: no shorter either way
    assert plan_run(task, far, start, groups=groups).order is None
    swapped = dict(demo)
    swapped["fork"] = [0.45, 0.40, 0.109, 0, 0, 0, 1]  # the fork well off to the robot's left
    swapped["knife"] = [0.50, -0.20, 0.109, 0, 0, 0, 1]  # the knife next to the placemat
    reordered = plan_run(task, swapped, start, groups=groups)
    assert reordered.order == (1, 0)
    assert reordered.length_m < plan_run(task, swapped, start).length_m - 0.05  # shorter than the taught order
    assert [name for _, name in reordered.primitives] == ["pick up fork", "place fork onto placemat",
                                                           "pick up knife", "place knife onto placemat"]
    path = reordered.path
    engaged = [task.object_names[task.generalization.object_frames[task.engagement_samples.index(int(path.source[h]))]
                                 .object_index] for h in path.engagements]
    assert engaged[:2] == ["fork", "placemat"] and engaged[2] == "knife"  # the fork is laid out first
    manager.close()


def test_perform_a_learned_task_on_request(learned_db, tmp_path):
    db = tmp_path / "kb.sqlite"
    shutil.copy(learned_db, db)
    manager = build_manager(open_knowledge_base(db), {"scene": "lay_out_table_demo"})
    say(manager, "hi robot")
    said = say(manager, "please perform the task lay out table for me")
    assert "I will perform lay out table" in said and manager.current == "perform"
    said = say(manager, "it is ready")
    assert "I am performing lay out table" in said and "Now:" not in said
    said = " | ".join(manager.wait("task"))
    assert "I have finished the task" in said and "Now:" not in said
    assert manager.current == "greeting"
    cell = manager.robot.sim.workcell
    mat = cell.object_pose(cell.body("placemat"))
    for name in ("knife", "fork"):
        pose = cell.object_pose(cell.body(name))
        assert np.hypot(pose[0] - mat[0], pose[1] - mat[1]) < 0.15, (name, pose)
        assert pose[2] > mat[2] + 0.002, name  # on top of the (3 mm) placemat, not beside it
    assert manager.robot.sim.arm.violations == []
    assert manager.robot.performer.executed_flips == 0
    task = manager.kb.find_task("lay out table")
    run, = manager.kb.records(task.id, "task_run")  # the run on request is kept, for datasets
    file_primitives = [n.name for n in task.root.primitives()]  # as the transcript's teacher introduced them
    assert [p["name"] for p in run["primitives"]] == file_primitives
    assert run["rate_hz"] == 50 and len(run["samples"]["t"]) > 100
    times = [p["t"] for p in run["primitives"]]
    assert times == sorted(times) and times[-1] < run["samples"]["t"][-1]
    manager.close()
    out = tmp_path / "dataset"
    from teachbot.cli import main

    assert main(["knowledge", "export-dataset", "lay", "out", "table", "-o", str(out), "--db", str(db)]) == 0
    import pyarrow.parquet as pq

    frames = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pylist()
    last = max(f["episode_index"] for f in frames)
    episode = [f for f in frames if f["episode_index"] == last]
    assert len(episode) == len(run["samples"]["t"])  # the run is the last episode, whole
    assert [x["content"] for x in episode[0]["language_persistent"]] == file_primitives


def test_an_unreachable_object_is_named(learned_db, tmp_path):
    scene = {"format": "teachbot-scene/1", "objects": [
        {"name": "table", "model": "platform", "pose": [0.58, 0.0, 0.0, 0, 0, 0, 1]},
        {"name": "knife", "model": "knife", "pose": [0.6, 0.186, 0.109, 0, 0, 0, 1]},
        {"name": "fork", "model": "fork", "pose": [0.601, 0.282, 0.109, 0, 0, 0, 1]},
        {"name": "placemat", "model": "placemat", "pose": [0.85, -0.45, 0.109, 0, 0, 0.3746, 0.9272]}],
        "robot_start": [0.489, 0.0, 0.446, 0.0, 0.4226, 0.0, 0.9063]}
    (tmp_path / "far_placemat.json").write_text(json.dumps(scene))
    manager = resumed(learned_db, tmp_path, scene=str(tmp_path / "far_placemat.json"))
    said = say(manager, "it is ready")
    assert "I cannot reach the placemat" in said and "closer" in said
    assert "knife" not in said.split("reach the")[1].split("where")[0]  # only the object that is out of reach
    assert not manager.robot.performer.running
    assert manager.robot.sim.arm.violations == []
    manager.close()


@pytest.mark.parametrize("station", ["sqlite", "postgresql"])
def test_a_task_exported_from_one_base_plans_the_same_run_from_a_fresh_one(learned_db, tmp_path, station, request):
    """Tasks that travel: Lay out Table, learned here, exported as a bundle and imported into a new base
    (another station's file, or a shared base on the tests' PostgreSQL server), plans the same run
    there, on the demonstration setup and on a new one."""
    from teachbot.cli import main

    bundle = tmp_path / "lay_out_table.bundle.json"
    assert main(["knowledge", "export", "lay", "out", "table", "-o", str(bundle), "--db", str(learned_db)]) == 0
    assert json.loads(bundle.read_text())["format"] == "teachbot-task-bundle/1"
    fresh = (str(tmp_path / "station2.sqlite") if station == "sqlite"
             else request.getfixturevalue("pg_server").new_database())
    assert main(["knowledge", "import", str(bundle), "--db", fresh, "--replace"]) == 0
    here, there = open_knowledge_base(learned_db, mode="read"), open_knowledge_base(fresh, mode="read")
    try:
        a, b = here.find_task("lay out table"), there.find_task("lay out table")
        assert b is not None and b.learned and b.id != 0
        assert b.root.to_structure(with_slots=True) == a.root.to_structure(with_slots=True)
        learned_a, learned_b = load_learned(here, a.id), load_learned(there, b.id)
        record = here.demonstrations(a.id)[-1]
        assert there.demonstrations(b.id)[-1] == record
        start = record["robot_start"]
        demo = {o["name"]: o["pose"] for o in record["objects"] if o["name"]}
        moved = dict(demo)
        moved["knife"] = [0.50, -0.20, 0.109, 0, 0, 0, 1]
        moved["fork"] = [0.45, 0.40, 0.109, 0, 0, 0, 1]
        for objects in (demo, moved):
            groups = [any_order_groups(t, {n.name: n.relationship for n in kb.task(i).root.walk() if not n.is_primitive},
                                       task_structure(kb.task(i).root))
                      for t, kb, i in ((learned_a, here, a.id), (learned_b, there, b.id))]
            assert groups[0] == groups[1]
            ra = plan_run(learned_a, objects, start, groups=groups[0])
            rb = plan_run(learned_b, objects, start, groups=groups[1])
            assert ra.order == rb.order and ra.primitives == rb.primitives and ra.skills == rb.skills
            assert np.array_equal(ra.path.positions, rb.path.positions)
            assert np.array_equal(ra.path.quaternions, rb.path.quaternions)
            assert np.array_equal(ra.path.linear_speed, rb.path.linear_speed)
        assert ra.order == (1, 0)  # the new setup is really another run: the fork first
        symmetric = {o.name: o.symmetry for o in here.objects()}
        assert {o.name: o.symmetry for o in there.objects() if o.name in demo} == {n: symmetric[n] for n in demo}
    finally:
        here.close()
        there.close()
