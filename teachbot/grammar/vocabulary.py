"""Vocabulary: the word lists the grammar's terminals are generated from.

Words come from the ``vocab/`` files of the project and from the knowledge base
(words learned in conversation); adding a word never means editing a ``.lark`` file.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

CATEGORIES: tuple[str, ...] = ("action", "object", "dir_prep", "modifier", "color")
_FILES = {"action": "actions.txt", "object": "objects.txt", "dir_prep": "dir_preps.txt",
          "modifier": "modifiers.txt", "color": "colors.txt"}

DEFAULT_VOCAB_DIR = Path(__file__).resolve().parents[2] / "vocab"


def _read_lines(path: Path) -> list[str]:
    lines = []
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.split("#", 1)[0].strip().lower()
        if line:
            lines.append(" ".join(line.split()))
    return lines


@dataclass(frozen=True)
class Vocabulary:
    """Phrases per category (each phrase one or more words) and number words with their values."""

    words: dict[str, frozenset[str]] = field(default_factory=dict)
    numbers: dict[str, int] = field(default_factory=dict)

    @classmethod
    def load(cls, directory: Path | None = None) -> "Vocabulary":
        directory = Path(directory) if directory else DEFAULT_VOCAB_DIR
        words = {cat: frozenset(_read_lines(directory / name)) for cat, name in _FILES.items()}
        numbers = {}
        for line in _read_lines(directory / "numbers.txt"):
            word, value = line.split()
            numbers[word] = int(value)
        return cls(words=words, numbers=numbers)

    def phrases(self, category: str) -> frozenset[str]:
        return self.words.get(category, frozenset())

    def with_words(self, additions: dict[str, set[str]] | list[tuple[str, str]]) -> "Vocabulary":
        """A new vocabulary with learned words added (``(word, category)`` pairs or a mapping)."""
        merged = {cat: set(ws) for cat, ws in self.words.items()}
        pairs = additions.items() if isinstance(additions, dict) else [(c, {w}) for w, c in additions]
        for cat, ws in pairs:
            merged.setdefault(cat, set()).update(" ".join(w.lower().split()) for w in ws)
        return replace(self, words={cat: frozenset(ws) for cat, ws in merged.items()})

    def all_words(self) -> frozenset[str]:
        """Every single word that occurs in some phrase or number."""
        out: set[str] = set(self.numbers)
        for phrases in self.words.values():
            for phrase in phrases:
                out.update(phrase.split())
        return frozenset(out)

    def category_of(self, phrase: str) -> list[str]:
        return [cat for cat, ws in self.words.items() if phrase in ws]
