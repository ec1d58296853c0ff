"""A learned task in the knowledge base: saved whole after learning or a refined run, loaded with
every correction the teacher gave since (each correction is committed the moment it is given)."""

from __future__ import annotations

import numpy as np

from teachbot.knowledge.base import KnowledgeBase
from teachbot.learning.feedback import Correction, refine_learned
from teachbot.learning.storage import LearnedTask, from_arrays, to_arrays

LEARNED_KIND = "learned_task"
RUN_RECORD = "task_run"  # a record of one run of the learned task (practice or on request), kept whole
PENDING_KIND = "practice_refinements"  # corrections given since the knowledge was last saved whole


def load_learned(kb: KnowledgeBase, task_id: int) -> LearnedTask | None:
    """The learned task with every correction the teacher gave since it was last saved (None if not learned)."""
    stored = kb.load_array_with_meta(task_id, LEARNED_KIND)
    if stored is None:
        return None
    task = from_arrays(*stored)
    pending = kb.load_record(task_id, PENDING_KIND) or {}
    for item in pending.get("corrections", [])[max(0, task.refinements - int(pending.get("base", 0))):]:
        w = np.zeros(task.n)
        start = int(item["start"])
        values = np.asarray(item["weights"], dtype=float)[: max(0, task.n - start)]
        w[start:start + len(values)] = values
        corr = Correction(**item["correction"]) if item.get("correction") else None
        refine_learned(task, w, corr, item.get("speed_factor"))
    return task


def save_learned(kb: KnowledgeBase, task_id: int, task: LearnedTask) -> None:
    """Keep the (refined) learned task whole: Γ_W, frames, blending, skills, speed factors."""
    array, meta = to_arrays(task)
    with kb.transaction():
        kb.save_array(task_id, LEARNED_KIND, array, meta=meta)
        kb.save_record(task_id, PENDING_KIND, {"base": task.refinements, "corrections": []})


def remember_correction(kb: KnowledgeBase, task_id: int, task: LearnedTask, weights: np.ndarray,
                        correction: Correction | None, speed_factor: float | None) -> None:
    """One correction, committed at once (a killed process loses none); ``weights`` (n,) over Γ_W."""
    nz = np.nonzero(weights > 0)[0]
    if not len(nz):
        return
    start, end = int(nz[0]), int(nz[-1])
    pending = kb.load_record(task_id, PENDING_KIND) or {"base": task.refinements - 1, "corrections": []}
    pending["corrections"].append({
        "start": start, "weights": [round(float(v), 5) for v in weights[start:end + 1]],
        "correction": vars(correction) if correction is not None else None,
        "speed_factor": speed_factor})
    kb.save_record(task_id, PENDING_KIND, pending)


def has_learned_motion(kb: KnowledgeBase, task_id: int) -> bool:
    return kb.load_array_with_meta(task_id, LEARNED_KIND) is not None
