"""The grammar: one Lark grammar for typed input, speech and transcripts.

``load_grammar(vocabulary)`` builds a :class:`Grammar`; ``Grammar.parse(text, stage)``
returns an intent (never raises) and ``Grammar.parse_name(name)`` the slots of a
task or subtask name. ``parse_name`` below uses the bundled vocabulary.
"""

from __future__ import annotations

from functools import lru_cache

from teachbot.grammar.normalize import normalize
from teachbot.grammar.parser import FAMILY_RULES, Grammar, NameSlots
from teachbot.grammar.vocabulary import Vocabulary

__all__ = ["FAMILY_RULES", "Grammar", "NameSlots", "Vocabulary", "load_grammar", "normalize", "parse_name"]


def load_grammar(vocabulary: Vocabulary | None = None) -> Grammar:
    return Grammar(vocabulary)


@lru_cache(maxsize=1)
def _bundled() -> Grammar:
    return Grammar(Vocabulary.load())


def parse_name(name: str) -> NameSlots | None:
    """Slots of a task/subtask name with the bundled vocabulary (None if it breaks §3.2.2's syntax)."""
    return _bundled().parse_name(name)
