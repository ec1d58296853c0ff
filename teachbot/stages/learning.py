"""Stage 5: the robot learns the demonstrated task (§3.3.1–3.3.3) and asks for help when it fails (§7.1.1.4).

The learner segments the kept demonstration, assigns the episodes to the
introduced primitive subtasks and generalizes the result. The robot reports in
plain words what it found, proposes how sibling subtasks relate (for the teacher
to confirm) and saves everything in the knowledge base. When the assignment
fails, or the teacher disagrees, the teacher corrects it by voice: "the next
segment should belong to X", "segmentation move forward/backward".
"""

from __future__ import annotations

from dataclasses import dataclass, field

from typing import Any

from teachbot import intents as I
from teachbot.execution.learned import has_learned_motion, save_learned
from teachbot.stages.base import Stage, StageContext
from teachbot.stages.learned_parts import clear_needing_demonstration
from teachbot.stages.structure import task_structure

SEGMENT_SHIFT_S = 0.5  # "segmentation move forward/backward" moves the boundary by this much
MIN_SEGMENT_S = 0.2  # every subtask keeps at least this much of the demonstration


def _segments_table(result):
    """What the learner found, for the screen: segments, subtasks, skills."""
    from rich.table import Table

    table = Table(title=f"{'learned' if result.success else 'not learned'}: {result.task.name} "
                        f"({len(result.episodes)} segments, {result.seconds:.2f} s)")
    for column in ("primitive subtask", "from (s)", "to (s)", "skills"):
        table.add_column(column)
    for span in result.spans:
        skills = ", ".join(f"{s.skill} at {s.t:.1f}" for s in result.skills if s.primitive == span.primitive)
        table.add_row(span.primitive, f"{span.start:.1f}", f"{span.end:.1f}", skills)
    return table


@dataclass
class _Review:
    """The partition the teacher is going through: primitive names and their (start, end) times."""

    spans: list[list] = field(default_factory=list)  # [name, start, end]
    cuts: list[float] = field(default_factory=list)  # times between the learner's episodes (the segments)
    position: int = 0  # the segment the robot announced last
    proposals: list[tuple[str, str]] = field(default_factory=list)  # (node name, relationship) to confirm


class LearningStage(Stage):
    name = "learning"
    title = "robot learning"
    accepts = frozenset({"yes", "no", "assign_segment", "segmentation_move", "pause"})
    examples = ("yes", "the next segment should belong to grasp knife", "segmentation move forward",
                "go to the demonstrate task in whole stage")

    def __init__(self, learner: Any = None) -> None:
        self._learner = learner  # made on first use: the learner's numpy/scipy imports slow start-up

    @property
    def learner(self):
        if self._learner is None:
            from teachbot.learning.learner import Learner

            self._learner = Learner()
        return self._learner

    def enter(self, ctx: StageContext) -> None:
        ctx.memory.learning = None
        ctx.say("learning_entered")
        all_entries = ctx.kb.demonstration_entries(ctx.task_id)
        entries = [rec for node, rec in all_entries if node is None]
        if not entries:
            ctx.say("no_demonstration")
            return
        root = ctx.kb.task(ctx.task_id).root
        if not root.primitives():
            ctx.say("no_structure")
            return
        from teachbot.learning.demonstration import demonstration_from_dict
        from teachbot.learning.stepwise import StepRecording

        try:
            demo = demonstration_from_dict(entries[-1])
            # step-by-step recordings (stage 3): a coarse hypothesis and more data for their subtasks
            steps = [StepRecording(node.name, demonstration_from_dict(rec)) for node_id, rec in all_entries
                     if node_id is not None and (node := root.find(node_id)) is not None]
            from teachbot.stages.reuse import task_priors

            # what earlier demonstrations showed of the reused and re-anchored subtasks: votes (issue 20)
            result = self.learner.learn(demo, task_structure(root), steps=steps, priors=task_priors(ctx.kb, ctx.task_id))
        except Exception as exc:  # a broken record must not end the teaching
            from teachbot.errors import describe

            ctx.say("learning_failed_input", problem=describe(exc))
            return
        review = _Review(spans=[[s.primitive, s.start, s.end] for s in result.spans],
                         cuts=sorted({float(e.t_end) for e in result.episodes[:-1]}))
        ctx.memory.learning = review
        ctx.memory.learning_record = entries[-1]
        ctx.show(_segments_table(result))
        ctx.memory.learning_result = result
        if result.success:
            ctx.say("learned_report", segments=len(result.episodes), seconds=result.seconds,
                    skills=[(s.skill, s.t) for s in result.skills],
                    objects=[(o.name or "an object", o.engaged_at) for o in result.objects])
            self._report_reuse(ctx, root, entries[-1])
            with ctx.kb.transaction():  # all that one learning produced, or nothing
                self._save(ctx, review, result)
                clear_needing_demonstration(ctx)  # learned again from a demonstration of the whole
            if result.structure is not None:
                review.proposals = [(n, r) for n, r in result.structure.relationships.items() if r != "sequential"]
            if self._next_proposal(ctx, review) == "next":
                ctx.memory.learning_done = True  # nothing to confirm: go on right away (see poll)
        else:
            if result.failure is not None:  # why, in the teacher's words (``learning.failure``)
                ctx.say("learning_failure_reason", failure=result.failure)
            ctx.say("learning_needs_help", primitives=len(review.spans))
            review.position = 0
            self._announce(ctx, review)

    @staticmethod
    def _report_reuse(ctx: StageContext, root, record: dict) -> None:
        """Which subtasks were reused (and which of those the robot did itself in the demonstration,
        its cues there counting as the teacher's; the others' key events voted for the partition of the
        teacher's demonstration), and which were learned new (those re-anchored from a learned one with
        its old demonstration as prior evidence) (issue 20)."""
        from teachbot.stages.reuse import ANCHORED_KIND, reused_parts

        parts = reused_parts(ctx.kb, ctx.task_id)
        anchored = reused_parts(ctx.kb, ctx.task_id, ANCHORED_KIND)
        if not parts and not anchored:
            return
        reused = [p.name for p in parts]
        performed = [e.get("text") for e in record.get("events", [])
                     if e.get("kind") == "performed" and e.get("action") == "start"]
        tops = [node for node in root.walk() if node.name in reused]
        inside = {below.id for node in tops for below in node.walk()}
        new = [n.name for n in root.children if n.id not in inside]
        if not reused:  # only re-anchored ones: the new subtasks are whatever the task has
            new = [n.name for n in root.children]
        new += [p.name for p in anchored if p.name not in new and p.node_id not in inside]
        ctx.say("reuse_report", reused=reused, performed=[n for n in reused if n in performed], new=new,
                voted=[p.name for p in parts if p.name not in performed and p.prior is not None],
                anchored=[(p.name, p.source_node) for p in anchored if p.prior is not None])

    def poll(self, ctx: StageContext) -> str | None:
        """Entering can finish the stage (learned, nothing to confirm): then the teaching moves on."""
        done, ctx.memory.learning_done = ctx.memory.learning_done, False
        return "next" if done else None

    # ---------------------------------------------------------------- dialogue
    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        review: _Review | None = ctx.memory.learning
        if review is None:
            ctx.say("no_demonstration")
            return None
        if review.proposals and isinstance(intent, (I.Yes, I.No)):
            node_name, relationship = review.proposals.pop(0)
            if isinstance(intent, I.Yes):
                node = next(n for n in ctx.kb.task(ctx.task_id).root.walk() if n.name == node_name)
                ctx.kb.set_relationship(node.id, relationship)
            return self._next_proposal(ctx, review)
        if isinstance(intent, I.AssignSegment):
            return self._reassign(intent, ctx, review)
        if isinstance(intent, I.SegmentationMove):
            return self._shift(intent.direction, ctx, review)
        if isinstance(intent, I.PauseHere):
            ctx.say("segment_paused", name=review.spans[review.position][0], start=review.spans[review.position][1])
            return None
        if isinstance(intent, I.Yes):
            if review.position < len(review.spans) - 1:
                review.position += 1
                self._announce(ctx, review)
                return None
            result, redone = self._with_partition(ctx, review, ctx.memory.learning_result)
            with ctx.kb.transaction():
                self._save(ctx, review, result)
            if redone:
                ctx.say("partition_confirmed")
            elif getattr(result, "generalization", None) is not None:
                ctx.say("partition_saved_motion_kept")
            else:
                ctx.say("partition_saved_unlearned")
                return None  # nothing to practise: the teacher demonstrates again (or changes the structure)
            return "next"
        if isinstance(intent, I.No):
            ctx.say("how_to_correct", name=review.spans[review.position][0])
            return None
        return None

    def _next_proposal(self, ctx: StageContext, review: _Review) -> str | None:
        if review.proposals:
            node_name, relationship = review.proposals[0]
            ctx.say("propose_relationship", name=node_name, relationship=relationship)
            return None
        ctx.say("learning_done")
        return "next"

    def _announce(self, ctx: StageContext, review: _Review) -> None:
        """Replay the segment in the simulator (when there is one), then say whose it is."""
        name, start, end = review.spans[review.position]
        if ctx.robot_side is not None and ctx.memory.learning_record:
            ctx.robot_side().replay(ctx.memory.learning_record, start, end)
        ctx.say("segment_belongs", index=review.position + 1, name=name, start=start, end=end)

    def _reassign(self, intent: I.AssignSegment, ctx: StageContext, review: _Review) -> str | None:
        """"the next segment should belong to X" / "the last segment should belong to X" (§7.1.1.4).

        The segments are the learner's episodes. While subtask j is shown, the next segment is the
        episode right after its end, and the last segment its final episode; either can only go to
        one of the two subtasks on each side of that boundary (the subtasks keep their order, eq.
        3-8a), and the boundary moves by that one episode. A subtask is never left without a
        segment of its own: the teacher is told why, and the partition stays as it was."""
        names = [s[0] for s in review.spans]
        if intent.primitive not in names:
            ctx.say("unknown_primitive", name=intent.primitive, names=names)
            return None
        j, target = review.position, names.index(intent.primitive)
        if j + 1 >= len(names):  # the last subtask: no boundary after it
            if target == j:
                ctx.say("segment_already", name=intent.primitive)
            else:
                ctx.say("no_segment_there", name=names[j])
            return None
        left, right = j, j + 1
        if target not in (left, right):
            ctx.say("segment_not_neighbour", name=intent.primitive, left=names[left], right=names[right])
            return None
        boundary = review.spans[left][2]
        if intent.which == "next":
            moved = next((c for c in review.cuts if c > boundary + 1e-6), review.spans[right][2])
            giver, taker = right, left
        else:
            moved = next((c for c in reversed(review.cuts) if c < boundary - 1e-6), review.spans[left][1])
            giver, taker = left, right
        if target != taker:
            ctx.say("segment_already", name=intent.primitive)
            return None
        start, end = review.spans[giver][1], review.spans[giver][2]
        rest = (end - moved) if giver == right else (moved - start)
        if rest < MIN_SEGMENT_S:
            ctx.say("segment_would_empty", name=names[giver], taker=intent.primitive)
            return None
        review.spans[left][2] = review.spans[right][1] = moved
        review.position = taker
        ctx.say("segment_reassigned", name=intent.primitive)
        self._announce(ctx, review)
        return None

    def _shift(self, direction: str, ctx: StageContext, review: _Review) -> str | None:
        """Move the start of the announced segment (its boundary with the one before) in time."""
        j = review.position
        if j == 0:
            ctx.say("first_segment_fixed")
            return None
        delta = SEGMENT_SHIFT_S if direction == "forward" else -SEGMENT_SHIFT_S
        prev, cur = review.spans[j - 1], review.spans[j]
        boundary = cur[1] + delta
        if boundary - prev[1] < MIN_SEGMENT_S or cur[2] - boundary < MIN_SEGMENT_S:
            ctx.say("segment_would_empty", name=prev[0] if delta < 0 else cur[0], taker=cur[0] if delta < 0 else prev[0])
            return None
        prev[2] = cur[1] = boundary
        ctx.say("boundary_moved", name=cur[0], start=boundary)
        return None

    def _with_partition(self, ctx: StageContext, review: _Review, result):
        """The learner's result redone on the partition the teacher confirmed (when it failed
        or the teacher changed it), so the task can be practised either way."""
        if result is None:
            return None, False
        spans = [tuple(s) for s in review.spans]
        learned = [(s.primitive, s.start, s.end) for s in result.spans]
        if result.success and spans == learned:
            return result, True
        if any(end <= start for _, start, end in spans):
            return result, False  # a subtask without a segment has no motion to generalize
        try:
            redone = self.learner.learn_partition(result, spans)
        except Exception:  # noqa: BLE001 - a partition that cannot be generalized keeps what there is
            return result, False
        ctx.memory.learning_result = redone
        return redone, True

    def _save(self, ctx: StageContext, review: _Review, result) -> None:
        """Keep the learned partition (and the learner's full result) in the knowledge base."""
        meta = result.to_json() if result is not None else {}
        meta["assignment"] = [{"primitive": n, "start": s, "end": e} for n, s, e in review.spans]
        ctx.kb.save_record(ctx.task_id, "learning_result", meta)
        gamma = getattr(result, "generalization", None)
        if gamma is not None:  # Γ_W (eq. 3-13) as one array: t, x, y, z, qx, qy, qz, qw per row
            import numpy as np

            ctx.kb.save_array(ctx.task_id, "trajectory_world",
                              np.column_stack([gamma.t, gamma.positions, gamma.quaternions]),
                              meta={"critical": [list(map(int, c)) for c in gamma.critical],
                                    "time_scale": float(gamma.time_scale)})
        structure = getattr(result, "structure", None)
        if structure is not None:
            ctx.kb.save_record(ctx.task_id, "task_knowledge", {
                "primitives": [{"name": k.name, "pre": vars(k.pre), "until": vars(k.until),
                                "skills": [vars(s) for s in k.skills], "objects": list(k.objects)}
                               for k in structure.primitives],
                "relationships": dict(structure.relationships)})
        if gamma is not None and getattr(result, "success", False):
            from teachbot.learning.storage import learned_task_from_result

            save_learned(ctx.kb, ctx.task_id, learned_task_from_result(result, spans=review.spans))
        if has_learned_motion(ctx.kb, ctx.task_id):
            ctx.kb.set_learned(ctx.task_id, True)  # learned means: its motion can be performed
