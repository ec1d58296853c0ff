"""JSGF speech grammars generated from teachbot's Lark grammar.

The Lark grammar is lenient (it parses typed input); a speech grammar must be
strict, because every optional or look-alike word is one more way to mishear.
``lark_to_jsgf`` walks the *compiled* rules of a ``lark.Lark`` instance (EBNF
already expanded into plain alternatives) from the requested top-level
families (rules named ``i_<family>``) and writes JSGF, with these changes:

- optional filler words (``options.fillers``, e.g. an optional "the") are kept
  in one form only: dropped (``filler_policy="drop"``) or always said
  (``"require"``); a filler that is not optional stays as it is;
- look-alike words are merged (``options.merge_words``, e.g. "steps" → "step");
- terminals that match free text (regular expressions with an unbounded
  language, ``%declare``d terminals) are replaced by the word list given in
  ``options.dictation`` for them; one without a list is an error naming it;
- the families in ``options.always`` (default ``i_stop``) are always included.

Terminals that are pure punctuation become nothing (``<NULL>``); alternatives
that cannot be spoken (digits, symbols) are left out.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Literal, Mapping, Sequence

from teachbot.errors import TeachbotError

if TYPE_CHECKING:  # pragma: no cover
    import lark

Phrase = tuple[str, ...]

_MAX_ALTERNATIVES = 5000
_WORD = re.compile(r"[a-z0-9']+(?:-[a-z0-9']+)*")


class JsgfError(TeachbotError):
    """The Lark grammar cannot be turned into a speech grammar; the message names the rule or terminal."""


DEFAULT_FILLERS: Mapping[str, str] = {}
"""Optional words (or rule names) and the one form the speech grammar keeps: said ("require") or left out
("drop"). Empty by default: on teachbot's grammar both fixed forms of an optional "the" lose sentences
teachers say (utterances.md has "switch to objects" and "go to the check background knowledge stage"),
which costs more than the acoustic ambiguity (see ``teachbot bench asr``)."""


@dataclass(frozen=True)
class JsgfOptions:
    """How strict the speech grammar is (see the module docstring)."""

    fillers: Mapping[str, Literal["drop", "require"]] = field(default_factory=lambda: dict(DEFAULT_FILLERS))
    filler_policy: Literal["apply", "keep"] = "apply"
    merge_words: Mapping[str, str] = field(default_factory=dict)
    dictation: Mapping[str, Sequence[str]] = field(default_factory=dict)
    always: tuple[str, ...] = ("i_stop",)
    drop_words: frozenset[str] = frozenset()
    max_repeats: int | None = 1
    """How often a repeated part (Lark's ``x+``/``x*``) may repeat in speech; ``None``: without limit."""
    extra_rules: Mapping[str, str] = field(default_factory=dict)
    """JSGF rules written as they are (name → body), for word lists to refer to as ``<name>``."""
    contexts: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    """Rule → {parent rule → variant name}: where ``parent`` refers to ``rule``, it refers to the variant
    instead, a copy of ``rule`` that ``dictation`` may give another word list (what a free-text slot can be
    depends on the sentence it is in)."""


@dataclass(frozen=True)
class JsgfGrammar:
    """A generated grammar: its ``text``, the ``words`` it uses, the ``families`` it covers."""

    text: str
    words: frozenset[str]
    families: tuple[str, ...]
    name: str
    public_rule: str = "utterance"


# -- terminals -----------------------------------------------------------------------------------

def _words_of(text: str) -> Phrase | None:
    """A spoken phrase for a literal string: ``()`` for punctuation only, ``None`` if unspeakable."""
    tokens = text.lower().split()
    out: list[str] = []
    for tok in tokens:
        core = tok.strip(".,;:!?\"()[]")
        if not core:
            continue
        if not _WORD.fullmatch(core):
            return None
        out.append(core)
    return tuple(out)


class _Unbounded(Exception):
    pass


def regex_language(pattern: str, flags: Iterable[str] = ()) -> list[str]:
    """Every string a regular expression matches, if it matches finitely many (else ``_Unbounded``).

    Only what word-list terminals use is supported: literals, alternation,
    groups, bounded repeats and small character classes; case-insensitivity
    makes no difference since speech is lower case.
    """
    try:
        from re import _parser as sre_parse  # Python >= 3.11
        from re import _constants as C
    except ImportError:  # pragma: no cover
        import sre_parse  # type: ignore
        import sre_constants as C  # type: ignore
    parsed = sre_parse.parse(pattern)

    def seq(items) -> list[str]:
        results = [""]
        for op, av in items:
            alts = node(op, av)
            results = [a + b for a in results for b in alts]
            if len(results) > _MAX_ALTERNATIVES:
                raise _Unbounded
        return results

    def node(op, av) -> list[str]:
        if op is C.LITERAL:
            return [chr(av)]
        if op is C.NOT_LITERAL or op is C.ANY or op is C.CATEGORY:
            raise _Unbounded
        if op is C.IN:
            chars: list[str] = []
            for iop, iav in av:
                if iop is C.LITERAL:
                    chars.append(chr(iav))
                elif iop is C.RANGE and iav[1] - iav[0] < 64:
                    chars.extend(chr(c) for c in range(iav[0], iav[1] + 1))
                else:
                    raise _Unbounded
            return chars
        if op is C.BRANCH:
            out: list[str] = []
            for branch in av[1]:
                out.extend(seq(branch))
            return out
        if op is C.SUBPATTERN:
            return seq(av[-1])
        if op in (C.MAX_REPEAT, C.MIN_REPEAT):
            lo, hi, body = av
            if hi is C.MAXREPEAT or hi > 8:
                raise _Unbounded
            inner = seq(body)
            out = []
            for count in range(lo, hi + 1):
                reps = [""]
                for _ in range(count):
                    reps = [a + b for a in reps for b in inner]
                out.extend(reps)
            return out
        if op is C.AT:
            return [""]
        raise _Unbounded

    items = list(parsed)
    branches = None
    if len(items) == 1 and items[0][0] is C.SUBPATTERN:
        inner = list(items[0][1][-1])
        if len(inner) == 1 and inner[0][0] is C.BRANCH:
            branches = inner[0][1][1]
    elif len(items) == 1 and items[0][0] is C.BRANCH:
        branches = items[0][1][1]
    if branches is None:
        return seq(parsed)
    out: list[str] = []
    unbounded = False
    for branch in branches:  # a terminal like NUMBER: "one" | "two" | /[0-9]+/ keeps its words
        try:
            out.extend(seq(branch))
        except _Unbounded:
            unbounded = True
    if unbounded and free_text(pattern, flags):
        raise _Unbounded
    return out


_PROBES = ("hello", "cutting", "zebra", "x", "cutting food", "eating soup")


def free_text(pattern: str, flags: Iterable[str] = ()) -> bool:
    """Whether a regex matches ordinary words (dictation) rather than only digits or symbols."""
    rflags = re.I if "i" in set(flags) else 0
    try:
        rx = re.compile(pattern, rflags)
    except re.error:
        return True
    return any(rx.fullmatch(p) for p in _PROBES)


def terminal_phrases(term, dictation: Mapping[str, Sequence[str]]) -> list[Phrase] | None:
    """The phrases a Lark terminal stands for (``[()]`` for punctuation), ``None`` if free text."""
    name = term.name
    if name in dictation:
        return _unique(p for p in (_words_of(s) for s in dictation[name]) if p)
    pattern = term.pattern
    kind = type(pattern).__name__
    if kind == "PatternStr":
        phrase = _words_of(pattern.value)
        return [phrase] if phrase is not None else []
    try:
        strings = regex_language(pattern.value, pattern.flags)
    except _Unbounded:
        return None if free_text(pattern.value, pattern.flags) else []
    except Exception:  # an exotic regex
        return None
    return _unique(p for p in (_words_of(s) for s in strings) if p is not None)


def _unique(items: Iterable[Phrase]) -> list[Phrase]:
    seen: dict[Phrase, None] = {}
    for item in items:
        seen.setdefault(item, None)
    return list(seen)


# -- rules ---------------------------------------------------------------------------------------

@dataclass
class _Sym:
    kind: Literal["rule", "term"]
    name: str


def lark_to_jsgf(parser: "lark.Lark", families: Sequence[str], *, options: JsgfOptions | None = None,
                 name: str = "teachbot") -> JsgfGrammar:
    """A strict JSGF grammar for ``families`` (rule names, ``i_…``) of a compiled Lark grammar."""
    options = options or JsgfOptions()
    rules: dict[str, list[list[_Sym]]] = {}
    for rule in parser.rules:
        parent = rule.origin.name
        expansion = [_Sym("term" if sym.is_term else "rule",
                          options.contexts.get(sym.name, {}).get(parent, sym.name) if not sym.is_term else sym.name)
                     for sym in rule.expansion]
        rules.setdefault(parent, []).append(expansion)
    for rname, variants in options.contexts.items():
        for variant in variants.values():
            if rname in rules:
                rules.setdefault(variant, [list(e) for e in rules[rname]])
    terminals = {t.name: t for t in parser.terminals}

    wanted = list(dict.fromkeys(families))
    for family in wanted:
        if family not in rules:
            raise JsgfError(f"the grammar has no rule '{family}' (known families: "
                            f"{', '.join(sorted(r for r in rules if r.startswith('i_'))) or 'none'}).")
    for family in options.always:
        if family in rules and family not in wanted:
            wanted.append(family)
    if not wanted:
        raise JsgfError("no utterance family was given for the speech grammar.")

    # phrases per terminal, after merging and dropping words
    term_cache: dict[str, list[Phrase] | None] = {}

    def phrases(tname: str) -> list[Phrase]:
        if tname not in term_cache:
            term = terminals.get(tname)
            if term is None:  # %declare'd: filled in by a lexer callback
                found = [tuple(p) for p in (_words_of(s) for s in options.dictation.get(tname, ())) if p]
                found = found or None
            else:
                found = terminal_phrases(term, options.dictation)
            if found is None:
                raise JsgfError(f"the terminal {tname} matches free text; give it a word list "
                                f"(JsgfOptions.dictation['{tname}']) to use it in speech.")
            merged = []
            for phrase in found:
                words = tuple(options.merge_words.get(w, w) for w in phrase)
                if any(w in options.drop_words for w in words):
                    continue
                merged.append(words)
            term_cache[tname] = _unique(merged)
        return term_cache[tname]  # type: ignore[return-value]

    def filler_of(sym: _Sym) -> str | None:
        """The filler policy that applies to this symbol, if it is a filler."""
        if sym.kind == "rule":
            return options.fillers.get(sym.name)
        ps = phrases(sym.name)
        if not ps or not all(len(p) == 1 and p[0] in options.fillers for p in ps):
            return None
        policies = {options.fillers[p[0]] for p in ps}
        return policies.pop() if len(policies) == 1 else None

    def strict(expansions: list[list[_Sym]]) -> list[list[_Sym]]:
        if options.filler_policy == "keep":
            return expansions
        keys = [tuple((s.kind, s.name) for s in exp if filler_of(s) is None) for exp in expansions]
        merit = [sum(1 if filler_of(s) == "require" else -1 for s in exp if filler_of(s) is not None)
                 for exp in expansions]
        best: dict[tuple, int] = {}
        for key, m in zip(keys, merit):
            best[key] = max(best.get(key, m), m)
        out: list[list[_Sym]] = []
        for exp, key, m in zip(expansions, keys, merit):
            if m == best[key] and not any(_same(g, exp) for g in out):
                out.append(exp)
        return out

    # reachable rules, breadth first, and the JSGF body of each
    emitted: dict[str, str] = {}
    used_terms: dict[str, None] = {}
    void: set[str] = set()
    order: list[str] = []
    queue = list(wanted)
    seen = set(queue)
    words: set[str] = set()
    dictated: dict[str, str] = {}
    for rname, phrases_given in options.dictation.items():
        if rname in rules:
            refs = [x[1:-1] for x in phrases_given if x.startswith("<") and x.endswith(">")]
            for ref_name in refs:
                if ref_name in options.extra_rules:
                    continue
                if ref_name not in rules:
                    raise JsgfError(f"the word list for '{rname}' refers to the rule '{ref_name}', "
                                    "which the grammar does not have.")
                if ref_name not in seen:
                    seen.add(ref_name)
                    queue.append(ref_name)
            alts = _unique(p for p in (_words_of(x) for x in phrases_given if not x.startswith("<")) if p)
            for p in alts:
                words.update(p)
            parts = [f"<{r}>" if r in options.extra_rules else f"<{_rule_id(r)}>" for r in refs]
            parts += [" ".join(p) for p in alts]
            dictated[rname] = " | ".join(parts) or "<VOID>"
    while queue:
        rname = queue.pop(0)
        order.append(rname)
        if rname in dictated:
            continue
        for exp in rules[rname]:
            for sym in exp:
                if sym.kind == "rule" and sym.name not in seen:
                    if sym.name not in rules:
                        raise JsgfError(f"rule '{rname}' refers to '{sym.name}', which has no definition.")
                    seen.add(sym.name)
                    queue.append(sym.name)

    # a rule is void if every expansion contains a void rule or an unspeakable terminal
    changed = True
    while changed:
        changed = False
        for rname in order:
            if rname in void:
                continue
            if rname in dictated:
                if dictated[rname] == "<VOID>":
                    void.add(rname)
                    changed = True
                continue
            if all(_exp_void(exp, void, phrases) for exp in rules[rname]):
                void.add(rname)
                changed = True

    def ref(sym: _Sym) -> str:
        if sym.kind == "rule":
            return f"<{_rule_id(sym.name)}>"
        ps = phrases(sym.name)
        if ps == [()]:
            return "<NULL>"
        if len(ps) == 1:  # a literal: written inline
            words.update(ps[0])
            return " ".join(ps[0])
        used_terms[sym.name] = None
        return f"<{_term_id(sym.name)}>"

    for rname in order:
        if rname in void:
            continue
        if rname in dictated:
            emitted[rname] = dictated[rname]
            continue
        alive = [exp for exp in strict(rules[rname]) if not _exp_void(exp, void, phrases)]
        base = [exp for exp in alive if not (exp and exp[0].kind == "rule" and exp[0].name == rname)]
        tails = [exp[1:] for exp in alive if exp and exp[0].kind == "rule" and exp[0].name == rname]
        base_text = factor([_seq(exp, ref).split() for exp in base]) if base else "<VOID>"
        if tails:  # left recursion (Lark's repetitions): R = base (tail)*
            tail_text = " | ".join(dict.fromkeys(_seq(t, ref) for t in tails))
            if options.max_repeats is None:
                body = f"({base_text}) ({tail_text})*"
            elif options.max_repeats <= 0:
                body = base_text
            else:
                nested = ""
                for _ in range(options.max_repeats):
                    nested = f"[({tail_text}){(' ' + nested) if nested else ''}]"
                body = f"({base_text}) {nested}"
        else:
            body = base_text
        emitted[rname] = body

    publics = [f for f in wanted if f not in void]
    if not publics:
        raise JsgfError(f"none of the families {', '.join(wanted)} can be spoken.")
    lines = ["#JSGF V1.0;", f"grammar {re.sub(r'[^A-Za-z0-9_]', '_', name)};", "",
             "public <utterance> = " + " | ".join(f"<{_rule_id(f)}>" for f in publics) + ";"]
    for rname in order:
        if rname in emitted:
            lines.append(f"<{_rule_id(rname)}> = {emitted[rname]};")
    for rname, body in options.extra_rules.items():
        lines.append(f"<{rname}> = {body};")
        words.update(t for t in _tokens(body) if not t.startswith("<") and t not in "()[]|*+")
    for tname in used_terms:
        ps = [p for p in phrases(tname) if p]
        alts = " | ".join(" ".join(p) for p in ps)
        empty = any(not p for p in phrases(tname))
        lines.append(f"<{_term_id(tname)}> = {'[' + alts + ']' if empty else alts};")
        for p in ps:
            words.update(p)
    return JsgfGrammar(text="\n".join(lines) + "\n", words=frozenset(words), families=tuple(publics), name=name)


def _exp_void(exp: list[_Sym], void: set[str], phrases) -> bool:
    for sym in exp:
        if sym.kind == "rule" and sym.name in void:
            return True
        if sym.kind == "term" and not phrases(sym.name):
            return True
    return False


def _same(a: list[_Sym], b: list[_Sym]) -> bool:
    return [(s.kind, s.name) for s in a] == [(s.kind, s.name) for s in b]


def _seq(exp: list[_Sym], ref) -> str:
    parts = [ref(s) for s in exp]
    parts = [p for p in parts if p != "<NULL>"] or ["<NULL>"]
    return " ".join(parts)


def factor(seqs: list[list[str]]) -> str:
    """Alternatives of token sequences as JSGF, with shared beginnings and endings written once.

    PocketSphinx copies a rule for every reference to it when it builds the
    search graph, so "a <x> | b <x>" is written "(a | b) <x>": a grammar with
    free-text slots in many sentences loads in a fraction of the time.
    """
    unique: list[list[str]] = []
    for seq in seqs:
        seq = [t for t in seq if t != "<NULL>"]
        if seq not in unique:
            unique.append(seq)
    optional = any(not s for s in unique)
    rest = [s for s in unique if s]
    if not rest:
        return "<NULL>"
    if len(rest) == 1:
        body = " ".join(rest[0])
        return f"[{body}]" if optional else body
    alts: list[str] = []
    # shared endings that are rule references (the expensive part) first
    by_last: dict[str, list[list[str]]] = {}
    for s in rest:
        by_last.setdefault(s[-1], []).append(s)
    remaining: list[list[str]] = []
    for s in rest:
        group = by_last.get(s[-1])
        if group is None:
            continue
        if s[-1].startswith("<") and len(group) > 1:
            alts.append(_group(factor([g[:-1] for g in group])) + " " + s[-1])
        else:
            remaining.extend(group)
        by_last.pop(s[-1])
    # then shared beginnings
    by_first: dict[str, list[list[str]]] = {}
    for s in remaining:
        by_first.setdefault(s[0], []).append(s)
    for head, group in by_first.items():
        if len(group) == 1:
            alts.append(" ".join(group[0]))
        else:
            tail = factor([g[1:] for g in group])
            alts.append(f"{head} {_group(tail)}" if tail != "<NULL>" else head)
    body = " | ".join(alts)
    if optional:
        return f"[{body}]"
    return body


def _group(text: str) -> str:
    """Parenthesize an alternation (anything with a top-level "|")."""
    if text.startswith("[") and text.endswith("]") and _balanced(text[1:-1]):
        return text
    depth = 0
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch == "|" and depth == 0:
            return f"({text})"
    return text


def _balanced(text: str) -> bool:
    depth = 0
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
            if depth < 0:
                return False
    return depth == 0


def _rule_id(name: str) -> str:
    return "r_" + re.sub(r"[^A-Za-z0-9_]", "_", name).strip("_") if not name.startswith("i_") else name


def _term_id(name: str) -> str:
    return "t_" + re.sub(r"[^A-Za-z0-9_]", "_", name)


from teachbot.hardware.audio.jsgf_sentences import _tokens, sentences  # noqa: E402  (the engines expand JSGF too)

__all__ = ["JsgfError", "JsgfGrammar", "JsgfOptions", "factor", "lark_to_jsgf", "regex_language", "sentences"]
