"""Text normalization before parsing: lower case, contractions expanded, punctuation dropped."""

from __future__ import annotations

import re
import unicodedata

_CONTRACTIONS = [
    (r"\bi'd\b", "i would"), (r"\bwe'd\b", "we would"), (r"\byou'd\b", "you would"),
    (r"\bi'm\b", "i am"), (r"\bwe're\b", "we are"), (r"\byou're\b", "you are"), (r"\bthey're\b", "they are"),
    (r"\blet's\b", "let us"), (r"\bcan't\b", "can not"), (r"\bcannot\b", "can not"), (r"\bwon't\b", "will not"),
    (r"\b(is|are|do|does|did|was|were|should|would|could|has|have)n't\b", r"\1 not"),
    (r"\b(it|that|what|there|here|this|he|she|who)'s\b", r"\1 is"),
    (r"\b(i|you|we|they)'ll\b", r"\1 will"), (r"\b(i|you|we|they)'ve\b", r"\1 have"),
    (r"'s\b", ""),  # possessive: "the object's name" -> "the object name"
]
_SPELLING = {"colour": "color", "colours": "colors", "grey": "grey", "practise": "practice",
             "tele-operation": "teleoperation", "okay": "okay", "sub-task": "subtask", "sub-tasks": "subtasks",
             "subtasks": "subtasks", "placemats": "placemats", "place-mat": "placemat"}


def normalize(text: object) -> str:
    """Canonical form of an utterance: lower-case ASCII words separated by single spaces."""
    s = unicodedata.normalize("NFKD", str(text)).encode("ascii", "ignore").decode("ascii").lower()
    s = s.replace("\u2019", "'").replace("`", "'")
    s = s.replace("sub-task", "subtask").replace("tele-operation", "teleoperation").replace("place-mat", "placemat")
    for pattern, repl in _CONTRACTIONS:
        s = re.sub(pattern, repl, s)
    s = re.sub(r"[^a-z0-9]+", " ", s)
    words = [_SPELLING.get(w, w) for w in s.split()]
    return " ".join(words)
