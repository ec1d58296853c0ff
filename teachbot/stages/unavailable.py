"""Stages whose robot parts have not landed yet: they say so plainly and offer navigation."""

from __future__ import annotations

from teachbot import intents as I
from teachbot.stages.base import Stage, StageContext


class UnavailableStage(Stage):
    """Stands in for a teaching stage that needs parts not built yet (never pretends to work)."""

    accepts = frozenset()
    examples = ("go to the previous teaching and learning stage", "go to the introduce overall task stage")

    def __init__(self, name: str, title: str, needs: str) -> None:
        self.name, self.title, self.needs = name, title, needs

    def enter(self, ctx: StageContext) -> None:
        ctx.say("stage_unavailable", title=self.title, needs=self.needs)

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        ctx.say("stage_unavailable", title=self.title, needs=self.needs)
        return None
