"""The stage table (§3.1.2, §4.2.5, Fig 4-10): which stage follows which, and the stage objects.

A plain data table rather than a framework: navigation needs only "next",
"previous" and jumps to a named stage, and progress lives in the knowledge base.
"""

from __future__ import annotations

from teachbot.stages.background import BackgroundStage
from teachbot.stages.demonstration import DemonstrationStage, StepwiseStage
from teachbot.stages.base import Stage
from teachbot.stages.greeting import ExplorationStage, GreetingStage
from teachbot.stages.introduction import IntroductionStage
from teachbot.stages.learning import LearningStage
from teachbot.stages.practice import PerformStage, PracticeStage

from teachbot.stages.names import TEACHING_ORDER

FINISHED = "finished"
NEXT: dict[str, str] = {"greeting": "exploration", **{a: b for a, b in zip(TEACHING_ORDER, TEACHING_ORDER[1:])},
                        "practice": FINISHED}
PREVIOUS: dict[str, str] = {b: a for a, b in zip(TEACHING_ORDER[1:], TEACHING_ORDER[2:])}
"""``previous`` of the background stage is none: the exploration is not a stage one goes back to."""


def resolve(current: str, target: str) -> str | None:
    """The stage that navigation ``target`` ("next", "previous" or a stage name) leads to from ``current``."""
    if target == "next":
        return NEXT.get(current)
    if target == "previous":
        return PREVIOUS.get(current)
    return target if target in TEACHING_ORDER or target in ("greeting", "perform") else None


def build_stages() -> dict[str, Stage]:
    stages: list[Stage] = [
        GreetingStage(), ExplorationStage(), BackgroundStage(), IntroductionStage(),
        StepwiseStage(), DemonstrationStage(),
        LearningStage(),
        PracticeStage(), PerformStage(),
    ]
    return {s.name: s for s in stages}


def stage_families(stages: dict[str, Stage]) -> dict[str, frozenset[str]]:
    """Intent families each of ``stages`` takes: its own, those every stage takes, and in the stages after the
    introduction the answers that change the structure that their speech grammars take
    (``editing.SPOKEN_EDIT_FAMILIES``)."""
    from teachbot.intents import ALWAYS_ACCEPTED
    from teachbot.stages.editing import EDITING_STAGES, SPOKEN_EDIT_FAMILIES

    return {name: stage.accepts | ALWAYS_ACCEPTED | (SPOKEN_EDIT_FAMILIES if name in EDITING_STAGES else frozenset())
            for name, stage in stages.items()}


def accepted_families() -> dict[str, frozenset[str]]:
    """Intent families each stage takes: what the typed grammar accepts in that stage, and so what its speech
    grammar must let the teacher say (``Grammar.stage_families``)."""
    return stage_families(build_stages())
