"""A learned subtask on its own (issue 20): its part of Γ_W, its skills, what must come before it."""

import numpy as np
import pytest

from teachbot.learning.adaptation import adapt
from teachbot.learning.storage import learned_task_from_result
from teachbot.learning.subtask import holding_at, learned_part, subtask_span, whole_weights

KNIFE_PICK = ("approach knife", "grasp knife", "move up knife")
KNIFE_PLACE = ("move knife down to placemat", "place knife onto placemat")


@pytest.fixture(scope="module")
def learned(learned_lay_out_table):
    return learned_task_from_result(learned_lay_out_table)


def test_a_subtask_spans_its_primitives_stretches(learned):
    stretches = {p.name: p for p in learned.primitives}
    span = subtask_span(learned, KNIFE_PICK)
    assert (span.start, span.end) == (stretches["approach knife"].start, stretches["move up knife"].end + 1)
    assert subtask_span(learned, ("grasp knife", "approach knife")) is None  # not in the learned order
    assert subtask_span(learned, ("pick up spoon",)) is None


def test_the_part_keeps_the_taught_motion_and_only_its_own_hand_actions(learned):
    span = subtask_span(learned, KNIFE_PICK + KNIFE_PLACE)  # lay out knife
    part = learned_part(learned, span, "lay out knife")
    assert part.n == span.end - span.start
    assert np.allclose(part.generalization.positions, learned.generalization.positions[span.start:span.end])
    assert [s.kind for s in part.skills] == ["close", "open"]  # the fork's close and open are not in it
    assert [p.name for p in part.primitives] == list(KNIFE_PICK + KNIFE_PLACE)
    assert part.engaged_objects() == ["knife", "placemat"]


def test_a_part_that_starts_at_the_task_start_adapts_back_to_the_taught_motion(learned):
    span = subtask_span(learned, KNIFE_PICK)
    part = learned_part(learned, span)
    frames = part.demonstration_poses()
    start = np.concatenate([learned.generalization.positions[0], learned.generalization.quaternions[0]])
    path = adapt(part.generalization, frames, start, names=part.object_names,
                 engagement_samples=part.engagement_samples)
    assert np.abs(path.positions - learned.generalization.positions[span.start:span.end]).max() < 1e-6


def test_a_subtask_that_starts_holding_names_the_one_before(learned):
    assert holding_at(learned, subtask_span(learned, KNIFE_PLACE)) == "grasp knife"
    assert holding_at(learned, subtask_span(learned, ("move up knife",))) == "grasp knife"
    assert holding_at(learned, subtask_span(learned, KNIFE_PICK)) is None
    fork = [p.name for p in learned.primitives if "fork" in p.name]
    assert fork and holding_at(learned, subtask_span(learned, fork[:1])) is None  # the knife was let go


def test_part_weights_land_on_the_parts_samples_of_the_whole(learned):
    span = subtask_span(learned, KNIFE_PLACE)
    w = whole_weights(np.ones(span.samples), span, learned.n)
    assert w.shape == (learned.n,) and w[span.start:span.end].all() and w.sum() == span.samples
