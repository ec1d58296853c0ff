"""Word graphs for PocketSphinx: a grammar's finite-state graph made deterministic and minimal.

PocketSphinx turns a JSGF grammar into a finite-state grammar (FSG) by copying every rule at every reference,
with a null transition around every optional part. A grammar generated from a lenient typed grammar (many
ways to say one thing, a free-text slot in many sentences) becomes a graph with tens of thousands of
transitions in which the same word sequence has many parallel paths, and the decoder follows all of them
at once: measured on teachbot's introduction grammar, 9,336 states and 71,953 transitions, decoding at
several times real time. The same language as a minimal deterministic graph (one path per word sequence,
equal endings shared) has 508 states and 7,669 transitions. This module reads an FSG as PocketSphinx writes it,
determinizes it (subset construction over the null transitions' closures) and minimizes it (partition
refinement), and gives the transitions back for ``Decoder.create_fsg``.

Filler words (``<sil>``, ``[NOISE]``) and alternative pronunciations (``word(2)``) in the input are dropped: the
decoder adds them again to the graph it searches.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_ALT = re.compile(r"\(\d+\)$")


@dataclass(frozen=True)
class WordGraph:
    """A deterministic word graph: states ``0 … n_states-1``, ``start``, the accepting ``finals`` and
    ``arcs`` ``(source, destination, word)``; at most one arc per (source, word)."""

    n_states: int
    start: int
    finals: frozenset[int]
    arcs: tuple[tuple[int, int, str], ...]

    @property
    def words(self) -> frozenset[str]:
        return frozenset(w for _, _, w in self.arcs)

    def accepts(self, words: str) -> bool:
        table = {(s, w): d for s, d, w in self.arcs}
        state = self.start
        for word in words.split():
            state = table.get((state, word))
            if state is None:
                return False
        return state in self.finals

    def fsg_transitions(self) -> tuple[int, list[tuple]]:
        """``(final_state, transitions)`` for ``Decoder.create_fsg``: one added final state reached by a null
        transition from every accepting state; probabilities uniform over each state's ways on."""
        final = self.n_states
        out_degree = [0] * self.n_states
        for s, _, _ in self.arcs:
            out_degree[s] += 1
        for s in self.finals:
            out_degree[s] += 1
        transitions: list[tuple] = [(s, d, 1.0 / out_degree[s], w) for s, d, w in self.arcs]
        transitions += [(s, final, 1.0 / out_degree[s]) for s in sorted(self.finals)]
        return final, transitions


def parse_fsg_text(text: str) -> tuple[int, int, int, list[tuple[int, int, str | None]]]:
    """``(n_states, start, final, arcs)`` of an FSG file (PocketSphinx's ``FsgModel.writefile``); a null
    transition has the word ``None``; fillers are left out and pronunciation variants folded into their word."""
    n_states = start = final = -1
    arcs: list[tuple[int, int, str | None]] = []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        key = parts[0]
        if key == "NUM_STATES":
            n_states = int(parts[1])
        elif key == "START_STATE":
            start = int(parts[1])
        elif key == "FINAL_STATE":
            final = int(parts[1])
        elif key in ("TRANSITION", "T"):
            src, dst = int(parts[1]), int(parts[2])
            word = parts[4] if len(parts) > 4 else None
            if word is not None:
                if word.startswith(("<", "[", "+")):
                    continue
                word = _ALT.sub("", word)
            arcs.append((src, dst, word))
    if min(n_states, start, final) < 0:
        raise ValueError("not a finite-state grammar: NUM_STATES, START_STATE or FINAL_STATE is missing")
    return n_states, start, final, arcs


def determinize(n_states: int, start: int, final: int, arcs: list[tuple[int, int, str | None]]) -> WordGraph:
    """The deterministic graph of the same language (subset construction; ``None`` words are null arcs)."""
    nulls: list[list[int]] = [[] for _ in range(n_states)]
    moves: list[list[tuple[str, int]]] = [[] for _ in range(n_states)]
    for s, d, w in arcs:
        if w is None:
            if s != d:
                nulls[s].append(d)
        else:
            moves[s].append((w, d))
    closures: dict[int, frozenset[int]] = {}

    def closure(state: int) -> frozenset[int]:
        if state not in closures:
            seen = {state}
            stack = [state]
            while stack:
                for nxt in nulls[stack.pop()]:
                    if nxt not in seen:
                        seen.add(nxt)
                        stack.append(nxt)
            closures[state] = frozenset(seen)
        return closures[state]

    first = closure(start)
    index = {first: 0}
    queue = [first]
    out: list[tuple[int, int, str]] = []
    finals = set()
    while queue:
        subset = queue.pop()
        here = index[subset]
        if final in subset:
            finals.add(here)
        targets: dict[str, set[int]] = {}
        for s in subset:
            for w, d in moves[s]:
                targets.setdefault(w, set()).update(closure(d))
        for w, states in targets.items():
            key = frozenset(states)
            if key not in index:
                index[key] = len(index)
                queue.append(key)
            out.append((here, index[key], w))
    return _trim(WordGraph(len(index), 0, frozenset(finals), tuple(out)))


def minimize(graph: WordGraph) -> WordGraph:
    """The minimal deterministic graph of the same language (Moore's partition refinement)."""
    by_source: list[list[tuple[str, int]]] = [[] for _ in range(graph.n_states)]
    for s, d, w in graph.arcs:
        by_source[s].append((w, d))
    block = [1 if s in graph.finals else 0 for s in range(graph.n_states)]
    count = len(set(block))
    while True:
        signatures: dict[tuple, int] = {}
        new_block = []
        for s in range(graph.n_states):
            sig = (block[s], tuple(sorted((w, block[d]) for w, d in by_source[s])))
            new_block.append(signatures.setdefault(sig, len(signatures)))
        if len(signatures) == count:
            break
        block, count = new_block, len(signatures)
    # renumber with the start state first
    order = {block[graph.start]: 0}
    for s in range(graph.n_states):
        order.setdefault(block[s], len(order))
    arcs = sorted({(order[block[s]], order[block[d]], w) for s, d, w in graph.arcs})
    finals = frozenset(order[block[s]] for s in graph.finals)
    return WordGraph(len(order), 0, finals, tuple(arcs))


def _trim(graph: WordGraph) -> WordGraph:
    """Without the states from which no accepting state can be reached (void parts of a grammar)."""
    back: dict[int, list[int]] = {}
    for s, d, _ in graph.arcs:
        back.setdefault(d, []).append(s)
    alive = set(graph.finals)
    stack = list(graph.finals)
    while stack:
        for s in back.get(stack.pop(), ()):
            if s not in alive:
                alive.add(s)
                stack.append(s)
    if len(alive) == graph.n_states:
        return graph
    if graph.start not in alive:
        return WordGraph(1, 0, frozenset(), ())
    order = {graph.start: 0}
    for s in sorted(alive):
        order.setdefault(s, len(order))
    arcs = tuple((order[s], order[d], w) for s, d, w in graph.arcs if s in alive and d in alive)
    return WordGraph(len(order), 0, frozenset(order[s] for s in graph.finals), arcs)


def minimal_graph(fsg_text: str) -> WordGraph:
    """The minimal deterministic word graph of an FSG file's language."""
    return minimize(determinize(*parse_fsg_text(fsg_text)))
