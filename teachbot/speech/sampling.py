"""Random sentences of the typed grammar: what a teacher may type (and so say) in a stage.

``TypedSampler`` walks the compiled Lark rules of a family at random, as the Lark parser would accept them,
with a repeated part (``x+``, ``x*``) repeated at most ``max_repeats`` more times (as in speech) and the
free-text slot filled with what can be said there: a known name, an object or colour word, or, in a naming
sentence where names are taught, a new name in §3.2.2's syntax made from the vocabulary. It reads the Lark
grammar only, never the speech grammar, so a test can check the speech grammar against it, and the benchmark
draws its held-out sentences from it.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Sequence

from teachbot.speech.grammars import FREE_RULE, SLOTS, SPEECH_DROP_WORDS, families_for, slot_kind

if TYPE_CHECKING:  # pragma: no cover
    from teachbot.grammar import Grammar


@dataclass
class TypedSampler:
    """Sentences of ``grammar``'s families; ``names`` are the known names; ``open_names``: naming sentences may
    give new names."""

    grammar: "Grammar"
    names: Sequence[str] = ()
    max_repeats: int = 1
    seed: int = 0
    _rules: dict = field(default_factory=dict, init=False, repr=False)
    _terms: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        for rule in self.grammar.lark.rules:
            self._rules.setdefault(rule.origin.name, []).append([(s.is_term, s.name) for s in rule.expansion])
        for term in self.grammar.lark.terminals:
            pattern = term.pattern
            if type(pattern).__name__ == "PatternStr":
                self._terms[term.name] = pattern.value
        vocab = self.grammar.vocabulary
        self._objects = sorted(vocab.phrases("object"))
        self._colors = sorted(vocab.phrases("color"))
        self._actions = sorted(vocab.phrases("action"))
        self._preps = sorted(vocab.phrases("dir_prep"))
        self._modifiers = sorted(m for m in vocab.phrases("modifier") if m not in vocab.numbers)

    # ------------------------------------------------------------------ slots
    def new_name(self) -> str:
        """A task or subtask name in §3.2.2's syntax from the vocabulary (as ``grammars.slot_rules`` allows)."""
        r = self.rng
        parts = [r.choice(self._actions)]
        if r.random() < 0.3:
            parts.append(r.choice(self._preps))
        if r.random() < 0.3:
            parts.append(r.choice(self._modifiers))
        parts.append(r.choice(self._objects))
        if r.random() < 0.15:
            parts += ["from", r.choice(self._objects)]
        if r.random() < 0.4:
            parts.append(r.choice(self._preps))
            if r.random() < 0.3:
                parts.append(r.choice(self._modifiers))
            parts.append(r.choice(self._objects))
        return " ".join(parts)

    def slot(self, parent: str, open_names: bool) -> str:
        """A value for the free-text slot of rule ``parent`` (``grammars.SLOT_OF_RULE``'s kinds)."""
        r = self.rng
        pools = {"<sp_name>": None, "<sp_object>": self._objects, "<sp_color>": self._colors,
                 "names": list(self.names)}
        parts = [p for p in SLOTS[slot_kind(parent, open_names)] if pools[p] is None or pools[p]]
        if not parts:
            raise _Unspeakable(parent)
        part = r.choice(parts)
        return self.new_name() if part == "<sp_name>" else r.choice(pools[part])

    # -------------------------------------------------------------- sentences
    def sentence(self, family: str, *, open_names: bool = False) -> str:
        words = self._expand(family, {}, open_names, parent=family)
        return " ".join(words)

    def _expand(self, rule: str, depth: dict, open_names: bool, parent: str) -> list[str]:
        if rule == FREE_RULE:
            return self.slot(parent, open_names).split()
        options = self._rules[rule]
        recursive = [e for e in options if e and not e[0][0] and e[0][1] == rule]
        base = [e for e in options if e not in recursive]
        pick = base
        if recursive and depth.get(rule, 0) < self.max_repeats and self.rng.random() < 0.5:
            pick = recursive
        expansion = self.rng.choice(pick)
        out: list[str] = []
        for is_term, name in expansion:
            if is_term:
                literal = self._terms.get(name)
                if literal is None:  # a regex terminal (digits): not said
                    raise _Unspeakable(name)
                out += literal.split()
            elif name == rule:
                inner = dict(depth)
                inner[rule] = inner.get(rule, 0) + 1
                out += self._expand(name, inner, open_names, parent=rule)
            else:
                out += self._expand(name, depth, open_names, parent=rule)
        return out

    def sentences(self, family: str, n: int, *, open_names: bool = False) -> list[str]:
        """``n`` sentences of ``family`` (fewer if it has fewer), without ones only digits or a dropped
        spelling (``SPEECH_DROP_WORDS``) can say."""
        out: list[str] = []
        tries = 0
        while len(out) < n and tries < 20 * n:
            tries += 1
            try:
                s = self.sentence(family, open_names=open_names)
            except _Unspeakable:
                continue
            if any(w in SPEECH_DROP_WORDS for w in s.split()):
                continue
            out.append(s)
        return out

    def for_stage(self, stage: str | None, n_per_family: int, *, open_names: bool) -> dict[str, list[str]]:
        """``n_per_family`` sentences of every family the typed grammar takes in ``stage``."""
        return {f: self.sentences(f, n_per_family, open_names=open_names) for f in families_for(self.grammar, stage)}


class _Unspeakable(Exception):
    pass
