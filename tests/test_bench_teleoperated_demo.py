"""The teleoperated source of demonstrations (issue 14): a scripted operator drives the real
teleoperation path; its ground truth comes from physics.

One short demonstration (pick up the knife, put it on the placemat, with a forced re-grasp
and a cue at every boundary) is recorded once for the module. While it runs, the test
measures the world on its own — the knife's pose every control period and its contacts
with the placemat — and checks the record's ground truth against those facts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.bench.teleoperated.names import (
    Kind,
    claim_phases,
    primitives_of,
    read_name,
)
from teachbot.bench.teleoperated.operator import (
    CUE_WORDS,
    FIRST_CUE,
    Operator,
    OperatorParams,
)
from teachbot.bench.teleoperated.record import lay_out_knife
from teachbot.bench.teleoperated_demo import record_teleoperated, teleoperated_corpus
from teachbot.hardware.models import BLOCK_SIZE, PLACEMAT_SIZE

FORCED = {"regrasp_prob": 1.0, "cue_prob": 1.0, "first_cue_prob": 1.0, "spurious_prob": 0.0,
          "repeat_prob": 0.0, "pace": 0.8, "reach_speed": 0.22, "mid_transport_pause_prob": 0.0}


class Probe:
    """The test's own measurements: the knife every control period, the world at the end."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.knife: list[tuple[float, ...]] = []
        self.on_mat: list[bool] = []
        self.final: dict = {}

    def ready(self, sim) -> None:
        cell = sim.workcell
        knife, mat = cell.body("knife"), cell.body("placemat")
        self.rest = cell.object_pose(knife)

        def sample(_t: float) -> None:
            if not sim.teleop.following:
                return
            self.t.append(sim.teleop.elapsed())
            self.knife.append(cell.object_pose(knife))
            self.on_mat.append(bool(cell.p.getContactPoints(knife.uid, mat.uid, physicsClientId=cell.client)))

        cell.add_controller(sample)

    def done(self, sim) -> None:
        cell = sim.workcell
        knife, mat = cell.body("knife"), cell.body("placemat")
        sim.advance(1.0)  # let it settle
        self.final = {"knife": cell.object_pose(knife), "mat": cell.object_pose(mat),
                      "contact": bool(cell.p.getContactPoints(knife.uid, mat.uid, physicsClientId=cell.client))}


@pytest.fixture(scope="module")
def demo():
    probe = Probe()
    record = record_teleoperated(lay_out_knife(), "lay_out_table_demo", 7, overrides=FORCED,
                                 on_ready=probe.ready, on_done=probe.done)
    return record, probe


def _primitive(record, name):
    return next(p for p in record["ground_truth"]["primitives"] if p["name"] == name)


def _gripper_changes(record):
    t = np.asarray(record["samples"]["t"])
    g = np.asarray(record["samples"]["gripper"])
    changes = np.flatnonzero(np.diff(g)) + 1
    return [(float(t[i]), int(g[i])) for i in changes]


# --------------------------------------------------------------------------- the record


def test_the_record_is_a_teleoperated_demonstration_the_learner_can_read(demo):
    from teachbot.learning.demonstration import demonstration_from_dict

    record, _ = demo
    parsed = demonstration_from_dict(record)
    assert record["format"] == "teachbot-demonstration/1" and parsed.rate_hz == 50.0
    assert parsed.n == len(record["samples"]["t"]) > 1000  # tens of seconds at 50 Hz
    assert np.all(np.diff(parsed.t) > 0)
    names = {o.name for o in parsed.objects}
    assert {"knife", "placemat"} <= names  # found by the exploration before "follow me"
    knife = next(o for o in parsed.objects if o.name == "knife")
    assert math.dist(knife.pose[:2], demo[1].rest[:2]) < 0.01  # the vision's estimate, not the truth itself
    assert {e.kind for e in parsed.events} == {"cue"}


def test_ground_truth_covers_the_demonstration_contiguously(demo):
    record, _ = demo
    gt = record["ground_truth"]
    assert gt["source"] == "teleoperated"
    prims = gt["primitives"]
    assert [p["name"] for p in prims] == ["pick up knife", "place knife onto placemat"]
    assert prims[0]["start"] == record["samples"]["t"][0] and prims[-1]["end"] == record["samples"]["t"][-1]
    (zone,) = gt["zones"]
    assert zone["after"] == 0 and zone["start"] <= prims[0]["end"] == prims[1]["start"] <= zone["end"]
    kinds = {e["kind"] for e in gt["physics_events"]}
    assert {"grip", "lift_off", "touch_down", "finger_contact_end", "on_target"} <= kinds


# --------------------------------------------------------------------------- against independent physics


def test_the_gripper_closes_inside_pick_up_and_opens_inside_place(demo):
    record, _ = demo
    pick, place = _primitive(record, "pick up knife"), _primitive(record, "place knife onto placemat")
    changes = _gripper_changes(record)
    closes = [t for t, g in changes if g == 1]
    opens = [t for t, g in changes if g == 0]
    # the forced re-grasp: close, open, close inside "pick up knife"; the release inside "place"
    assert len(closes) == 2 and len(opens) == 2
    assert pick["start"] < closes[0] < opens[0] < closes[1] < pick["end"]
    assert place["start"] < opens[1] < place["end"]


def test_the_knife_is_lifted_clear_within_pick_up_and_carried_in_place(demo):
    record, probe = demo
    pick = _primitive(record, "pick up knife")
    t = np.asarray(probe.t)
    z = np.asarray([p[2] for p in probe.knife])
    rest_z = probe.rest[2]
    # "pick up" covers the lift until the knife is clear of its support (20 mm)
    during = (t >= pick["start"]) & (t <= pick["end"])
    assert z[during].max() >= rest_z + 0.02
    i_end = int(np.searchsorted(t, pick["end"]))
    assert z[i_end] >= rest_z + 0.02
    # and it is still where it was picked up, horizontally: the transport is the next primitive's
    xy = np.asarray([p[:2] for p in probe.knife])
    assert np.linalg.norm(xy[i_end] - np.asarray(probe.rest[:2])) < 0.03
    # the knife first touches the placemat within "place knife onto placemat"
    place = _primitive(record, "place knife onto placemat")
    first_touch = t[np.argmax(probe.on_mat)]
    assert any(probe.on_mat) and place["start"] < first_touch < place["end"]


def test_the_knife_ends_on_the_placemat(demo):
    _, probe = demo
    knife, mat = probe.final["knife"], probe.final["mat"]
    assert probe.final["contact"]
    local = Rotation.from_quat(mat[3:]).inv().apply(np.subtract(knife[:3], mat[:3]))
    assert abs(local[2] - PLACEMAT_SIZE[2]) < 0.003  # resting on its top
    half = np.asarray(PLACEMAT_SIZE[:2]) / 2 - BLOCK_SIZE[1] / 2
    assert abs(local[0]) < half[0] and abs(local[1]) < half[1]  # within the mat
    tilt = math.degrees(math.acos(min(1.0, Rotation.from_quat(knife[3:]).apply([0, 0, 1.0])[2])))
    assert tilt < 3.0  # standing upright


# --------------------------------------------------------------------------- cues


def test_cues_follow_the_contracts_timing(demo):
    record, _ = demo
    cues = [e for e in record["events"] if e["kind"] == "cue"]
    assert cues[0]["text"] == FIRST_CUE and all(c["text"] in CUE_WORDS for c in cues[1:])
    # "first step": from 0.5 s before to 1.5 s after the tool starts to move
    t = np.asarray(record["samples"]["t"])
    pos = np.asarray(record["samples"]["pose"])[:, :3]
    moved = t[np.argmax(np.linalg.norm(pos - pos[0], axis=1) > 0.002)]
    assert moved - 0.8 <= cues[0]["t"] <= moved + 1.5
    # every boundary got its cue (forced), within the window around its transition zone
    (zone,) = record["ground_truth"]["zones"]
    assert any(zone["start"] - 0.5 <= c["t"] <= zone["end"] + 1.5 for c in cues[1:])
    assert len(cues) == 2  # no spurious and no repeated cue when those are switched off


def test_the_cue_offset_model_stays_within_the_window():
    class _Rng:
        def __init__(self):
            self.g = np.random.default_rng(0)

        def beta(self, a, b):
            return self.g.beta(a, b)

    op = Operator.__new__(Operator)
    op.rng = _Rng()
    offsets = np.array([op._cue_offset() for _ in range(4000)])
    assert offsets.min() >= -0.5 and offsets.max() <= 1.5
    assert abs(offsets.mean() - 0.3) < 0.03  # −0.5 + 2·E[Beta(2, 3)] = −0.5 + 2·0.4


# --------------------------------------------------------------------------- names and corpus


@pytest.mark.parametrize("name, actions, kind, obj, target", [
    ("pick up knife", ["close"], Kind.PICK_UP, "knife", None),
    ("pick fork", ["close"], Kind.GRASP, "fork", None),  # not in vocab/actions.txt: the fallback reads it
    ("approach fork", [], Kind.APPROACH, "fork", None),
    ("move to knife", [], Kind.APPROACH, "knife", None),
    ("move up knife", [], Kind.LIFT, "knife", None),
    ("lift fork", [], Kind.LIFT, "fork", None),
    ("move knife down to placemat", [], Kind.MOVE_DOWN, "knife", "placemat"),
    ("move this bottle to cup", [], Kind.MOVE_TO, "bottle", "cup"),
    ("lay fork on placemat", ["open"], Kind.PLACE, "fork", "placemat"),
    ("pour bottle into cup", [], Kind.POUR, "bottle", "cup"),
    ("wiggle knife", ["close"], Kind.GRASP, "knife", None),  # an unknown verb: its hand action decides
])
def test_names_are_read_by_the_contracts_verbs(name, actions, kind, obj, target):
    r = read_name(name, actions)
    assert (r.kind, r.obj, r.target) == (kind, obj, target)


def test_phases_go_to_the_primitives_the_contract_names():
    from teachbot.bench.teleoperated.record import _bundled, make_table

    def covers(task):
        claims = claim_phases([read_name(n, h) for n, h in primitives_of(task)])
        return [[p for _, p in claims.phases_of(i)] for i in range(len(claims.readings))]

    assert covers(_bundled("lay_out_table")) == [
        ["reach"], ["fine_grasp"], ["lift"], ["transport", "descent"], ["fine_place"],
        ["reach", "fine_grasp", "lift"], ["transport", "descent", "fine_place"]]
    assert covers(_bundled("pour_liquid")) == [
        ["reach", "fine_grasp", "lift"], ["transport", "pour"], ["transport2", "descent", "fine_place"]]
    # Fig 6-16: "move fork to placemat" after "pick fork" takes the lift and, before the release, the descent
    assert covers(make_table())[4] == ["lift", "transport", "descent"]
    with pytest.raises(ValueError):
        claim_phases([read_name("place knife onto placemat", ["open"])])  # nothing picked up yet


def test_the_corpus_covers_the_thesis_tasks_and_long_structures():
    from teachbot.hardware.scene import load_scene

    corpus = teleoperated_corpus()
    assert len(corpus) >= 48
    tasks = {task["name"] for _, task, _, _ in corpus}
    assert {"lay out table", "pour liquid", "make table"} <= tasks
    long = {task["name"] for _, task, _, _ in corpus if 8 <= len(primitives_of(task)) <= 12}
    assert len(long) >= 2
    assert len({label for label, *_ in corpus}) == len(corpus)
    for _, task, scene, _ in corpus:  # every entry can be demonstrated in its scene
        claims = claim_phases([read_name(n, h) for n, h in primitives_of(task)])
        present = {o.name for o in load_scene(scene).objects}
        assert all(e.obj in present and e.place_on in present for e in claims.engagements)
    assert 2 <= len(teleoperated_corpus(quick=True)) <= 3


def test_unknown_operator_parameters_are_refused():
    with pytest.raises(ValueError, match="regrasp"):
        OperatorParams().with_overrides({"regrasp": 1.0})
