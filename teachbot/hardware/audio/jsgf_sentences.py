"""The sentences of a JSGF grammar (the constructs ``teachbot.speech.jsgf.lark_to_jsgf`` writes).

Engines that take a phrase list rather than a grammar (Vosk) expand the JSGF they are given with it; tests use it
to sample a grammar.
"""

from __future__ import annotations

import itertools
import re

Phrase = tuple[str, ...]


def _unique(items):
    seen: dict = {}
    for item in items:
        seen.setdefault(item, None)
    return list(seen)


def sentences(grammar, limit: int = 1000) -> list[str]:
    """Up to ``limit`` sentences of a generated grammar (for phrase-list engines and tests).

    Only the constructs ``lark_to_jsgf`` writes are understood: rule references,
    alternatives, ``[...]``, ``(...)``, ``( … )*`` (taken zero or one time), words.
    """
    text = grammar if isinstance(grammar, str) else grammar.text  # JSGF text, or anything with a ``text``
    bodies: dict[str, str] = {}
    public = None
    for m in re.finditer(r"(public\s+)?<([^>]+)>\s*=\s*(.*?);\s*$", text, flags=re.M):
        bodies[m.group(2)] = m.group(3)
        if m.group(1) and public is None:
            public = m.group(2)
    if public is None:
        return []
    cache: dict[str, list[Phrase]] = {}

    def expand_rule(rname: str, depth: int) -> list[Phrase]:
        if rname == "NULL":
            return [()]
        if rname == "VOID":
            return []
        if rname in cache:
            return cache[rname]
        if depth > 30:
            return []
        result = expand(_tokens(bodies.get(rname, "<VOID>")), depth + 1)
        cache[rname] = result
        return result

    def expand(tokens: list[str], depth: int) -> list[Phrase]:
        pos = 0

        def alternatives() -> list[Phrase]:
            nonlocal pos
            out: list[Phrase] = []
            while True:
                out.extend(sequence())
                if pos < len(tokens) and tokens[pos] == "|":
                    pos += 1
                    continue
                return _unique(out)[: limit * 4]

        def sequence() -> list[Phrase]:
            nonlocal pos
            acc: list[Phrase] = [()]
            while pos < len(tokens) and tokens[pos] not in ("|", ")", "]"):
                tok = tokens[pos]
                pos += 1
                if tok in ("(", "["):
                    inner = alternatives()
                    pos += 1  # closing bracket
                    if tok == "[":
                        inner = [()] + inner
                    if pos < len(tokens) and tokens[pos] in ("*", "+"):
                        star = tokens[pos] == "*"
                        pos += 1
                        inner = ([()] if star else []) + inner
                    items = inner
                elif tok.startswith("<"):
                    items = expand_rule(tok[1:-1], depth)
                else:
                    items = [(tok,)]
                acc = list(itertools.islice((a + b for a in acc for b in items), limit * 4))
            return acc

        return alternatives()

    found = expand_rule(public, 0)
    return [" ".join(p) for p in found if p][:limit]


def _tokens(body: str) -> list[str]:
    body = re.sub(r"/[0-9.eE+-]+/", " ", body)  # weights: every alternative is a sentence all the same
    return re.findall(r"<[^>]+>|[()\[\]|*+]|[^\s()\[\]|*+<>]+", body)
