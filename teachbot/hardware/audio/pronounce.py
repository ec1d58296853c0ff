"""Pronunciations (ARPABET, as the CMU dictionary writes them) for words a dictionary lacks.

The bundled US-English dictionary has about 134,000 words but not every word a
teacher uses ("teleoperation", "subtask") nor every word learned at run time.
A recognizer asked to use a grammar with an unknown word fails, so every word is
given a pronunciation before a grammar is loaded. Sources, tried in order:

1. a small table of teachbot's own words;
2. a split into dictionary words ("subtasks" = "sub" + "tasks", "teleoperation"
   = "tele" + "operation");
3. espeak-ng's phonemes (IPA) mapped to ARPABET, when espeak-ng is installed;
4. spelling rules, which always give something speakable.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass, field
from typing import Callable, Mapping

ARPABET = frozenset(
    "AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH UH UW V W Y Z ZH".split()
)

TEACHBOT_WORDS: Mapping[str, str] = {
    "teleoperation": "T EH L IY AA P ER EY SH AH N",
    "subtask": "S AH B T AE S K",
    "subtasks": "S AH B T AE S K S",
    "placemat": "P L EY S M AE T",
    "placemats": "P L EY S M AE T S",
}

VARIANTS: Mapping[str, tuple[str, ...]] = {
    # espeak-ng's /f/ under a microphone-like noise floor is taken for /θ/ by the bundled US model: "first
    # subtask" was heard as "third/fourth/fifth subtask" and "first step" missed (``teachbot bench asr``:
    # 14 of 448 in-grammar clips wrong, 7 with this variant). A variant as the model hears it, not as anybody
    # says it; the bench corpus has "the third subtask is …" to catch what it costs the other ordinals.
    "first": ("TH ER S T",),
}
"""Alternative pronunciations added beside the dictionary's (PocketSphinx writes them ``first(21)``; the grammar
search tries every variant and reports the word). Each one was measured by ``teachbot bench asr``."""

# IPA as espeak-ng writes it for en-us, longest symbols first when matched.
_IPA: Mapping[str, str] = {
    "əʊ": "OW", "əɪ": "OY", "tʃ": "CH", "dʒ": "JH", "aɪ": "AY", "aʊ": "AW", "eɪ": "EY", "oʊ": "OW", "ɔɪ": "OY",
    "ɑːɹ": "AA R", "ɔːɹ": "AO R", "ɪɹ": "IH R", "ɛɹ": "EH R", "ʊɹ": "UH R", "iə": "IY AH",
    "ɑː": "AA", "ɔː": "AO", "iː": "IY", "uː": "UW", "ɜː": "ER", "ɚ": "ER", "ɝ": "ER",
    "ɑ": "AA", "ɒ": "AA", "æ": "AE", "ʌ": "AH", "ə": "AH", "ɐ": "AH", "ɔ": "AO", "ɛ": "EH",
    "ɪ": "IH", "ᵻ": "IH", "i": "IY", "ʊ": "UH", "u": "UW", "e": "EY", "o": "OW", "a": "AE",
    "p": "P", "b": "B", "t": "T", "d": "D", "k": "K", "ɡ": "G", "g": "G", "f": "F", "v": "V",
    "θ": "TH", "ð": "DH", "s": "S", "z": "Z", "ʃ": "SH", "ʒ": "ZH", "h": "HH", "m": "M",
    "n": "N", "ŋ": "NG", "l": "L", "ɹ": "R", "r": "R", "j": "Y", "w": "W", "ɾ": "T", "ʔ": "T",
    "x": "K", "ɬ": "L",
}
_IPA_KEYS = sorted(_IPA, key=len, reverse=True)
_IPA_SKIP = set("ˈˌː‍̩ .-_'")

# Spelling rules, longest letter groups first: a last resort that is never empty.
_LETTERS: Mapping[str, str] = {
    "tion": "SH AH N", "sion": "ZH AH N", "ough": "AO", "igh": "AY", "tch": "CH", "sch": "S K",
    "ch": "CH", "sh": "SH", "th": "TH", "ph": "F", "wh": "W", "ck": "K", "ng": "NG", "qu": "K W",
    "ee": "IY", "ea": "IY", "oo": "UW", "ou": "AW", "ow": "OW", "oa": "OW", "ai": "EY", "ay": "EY",
    "oi": "OY", "oy": "OY", "au": "AO", "aw": "AO", "er": "ER", "ir": "ER", "ur": "ER", "ar": "AA R",
    "or": "AO R", "ie": "IY", "ey": "IY",
    "a": "AE", "b": "B", "c": "K", "d": "D", "e": "EH", "f": "F", "g": "G", "h": "HH", "i": "IH",
    "j": "JH", "k": "K", "l": "L", "m": "M", "n": "N", "o": "AA", "p": "P", "q": "K", "r": "R",
    "s": "S", "t": "T", "u": "AH", "v": "V", "w": "W", "x": "K S", "y": "Y", "z": "Z",
    "0": "Z IH R OW", "1": "W AH N", "2": "T UW", "3": "TH R IY", "4": "F AO R", "5": "F AY V",
    "6": "S IH K S", "7": "S EH V AH N", "8": "EY T", "9": "N AY N",
}
_LETTER_KEYS = sorted(_LETTERS, key=len, reverse=True)


def espeak_pronunciations(words, voice: str) -> dict[str, str]:
    """ARPABET for each word as espeak-ng's ``voice`` says it (one espeak-ng run for all); ``{}`` without it."""
    words = [w for w in dict.fromkeys(words) if valid_word(w)]
    exe = shutil.which("espeak-ng") or shutil.which("espeak")
    if not exe or not words:
        return {}
    try:
        out = subprocess.run([exe, "-q", "--ipa", "-v", voice], input="\n".join(words) + "\n", capture_output=True,
                             text=True, timeout=60, check=False).stdout
    except (OSError, subprocess.SubprocessError):
        return {}
    lines = [line.strip() for line in out.splitlines() if line.strip()]
    if len(lines) != len(words):  # espeak-ng joined or split a line: nothing is safe to pair up
        return {}
    found = {}
    for word, ipa in zip(words, lines):
        phones = ipa_to_arpabet(ipa)
        if phones and len(ipa.split()) == 1:
            found[word] = phones
    return found


ACCENT_TABLE = "accent_pronunciations.json"
"""``teachbot/data/accent_pronunciations.json``: ``espeak_pronunciations`` of every word of teachbot's grammar and
vocabulary for each accent voice, written once (``python -m teachbot.hardware.audio.pronounce --accents``), so
that recognition is the same on a machine without espeak-ng."""


def _accent_table() -> dict[str, dict[str, str]]:
    import json
    from importlib import resources

    try:
        data = json.loads(resources.files("teachbot.data").joinpath(ACCENT_TABLE).read_text(encoding="utf-8"))
    except (FileNotFoundError, ModuleNotFoundError, json.JSONDecodeError):
        return {}
    return data.get("voices", {}) if data.get("format") == "teachbot-pronunciations/1" else {}


_TABLE: dict[str, dict[str, str]] | None = None


def accent_pronunciations(words, voice: str) -> dict[str, str]:
    """ARPABET of each word as espeak-ng's ``voice`` says it: from the committed table, and for words it lacks
    (learned ones) from espeak-ng when it is installed."""
    global _TABLE
    if _TABLE is None:
        _TABLE = _accent_table()
    table = _TABLE.get(voice, {})
    words = [w for w in dict.fromkeys(words) if valid_word(w)]
    found = {w: table[w] for w in words if table.get(w)}
    rest = [w for w in words if w not in table]
    if rest:
        found.update(espeak_pronunciations(rest, voice))
    return found


def valid_word(word: str) -> bool:
    """A word a JSGF grammar and a dictionary can hold: lower-case letters, digits, apostrophes."""
    return bool(re.fullmatch(r"[a-z0-9][a-z0-9'\-]*", word))


def ipa_to_arpabet(ipa: str) -> str:
    """ARPABET phones for espeak-ng IPA (stress, length and ties dropped); unknown symbols skipped."""
    phones: list[str] = []
    i = 0
    while i < len(ipa):
        ch = ipa[i]
        if ch in _IPA_SKIP or ch.isspace():
            i += 1
            continue
        for key in _IPA_KEYS:
            if ipa.startswith(key, i):
                phones.extend(_IPA[key].split())
                i += len(key)
                break
        else:
            i += 1
    return " ".join(phones)


def spell_out(word: str) -> str:
    """ARPABET from spelling rules; a silent final "e" after a consonant is dropped."""
    w = re.sub(r"[^a-z0-9]", "", word.lower())
    if len(w) > 2 and w.endswith("e") and w[-2] not in "aeiouy":
        w = w[:-1]
    phones: list[str] = []
    i = 0
    while i < len(w):
        for key in _LETTER_KEYS:
            if w.startswith(key, i):
                phones.extend(_LETTERS[key].split())
                i += len(key)
                break
        else:
            i += 1
    # collapse doubled consonants ("ll" -> L)
    out: list[str] = []
    for p in phones:
        if not out or out[-1] != p or p in {"AA", "AE", "AH", "EH", "IH", "IY", "UW", "OW"}:
            out.append(p)
    return " ".join(out) or "AH"


@dataclass
class Pronouncer:
    """Finds a pronunciation for any word.

    ``lookup`` answers from the engine's dictionary (``None`` when absent);
    ``extra`` adds or overrides pronunciations; ``use_espeak`` allows asking
    espeak-ng (if it is installed) before falling back to spelling rules.
    """

    lookup: Callable[[str], str | None]
    extra: Mapping[str, str] = field(default_factory=dict)
    use_espeak: bool = True
    espeak_voice: str = "en-us"

    def known(self, word: str) -> bool:
        return self.lookup(word) is not None

    def pronounce(self, word: str) -> tuple[str, str]:
        """``(phones, source)`` for ``word``; source is one of dictionary/teachbot/compound/espeak/spelling."""
        word = word.lower()
        if word in self.extra:
            return self.extra[word], "given"
        found = self.lookup(word)
        if found:
            return found, "dictionary"
        if word in TEACHBOT_WORDS:
            return TEACHBOT_WORDS[word], "teachbot"
        compound = self._compound(word)
        if compound:
            return compound, "compound"
        if self.use_espeak:
            phones = self._espeak(word)
            if phones:
                return phones, "espeak"
        return spell_out(word), "spelling"

    def _compound(self, word: str) -> str | None:
        """Split into at most three dictionary words, preferring the fewest and longest parts."""
        parts = [p for p in re.split(r"[-']", word) if p]
        if len(parts) > 1:
            found = [self.lookup(p) or self._compound(p) for p in parts]
            return " ".join(found) if all(found) else None
        best: list[str] | None = None
        n = len(word)

        def search(start: int, acc: list[str]) -> None:
            nonlocal best
            if start == n:
                if best is None or len(acc) < len(best):
                    best = list(acc)
                return
            if len(acc) >= 3:
                return
            for end in range(n, start + 2, -1):  # parts of three letters or more
                phones = self.lookup(word[start:end])
                if phones:
                    acc.append(phones)
                    search(end, acc)
                    acc.pop()
                    if best is not None and len(best) <= len(acc) + 1:
                        return

        search(0, [])
        return " ".join(best) if best else None

    def _espeak(self, word: str) -> str | None:
        exe = shutil.which("espeak-ng") or shutil.which("espeak")
        if not exe:
            return None
        try:
            out = subprocess.run([exe, "-q", "--ipa", "-v", self.espeak_voice, word], capture_output=True,
                                 text=True, timeout=10, check=False).stdout
        except (OSError, subprocess.SubprocessError):
            return None
        phones = ipa_to_arpabet(out.strip())
        return phones or None


def main(argv: list[str] | None = None) -> int:
    """``--accents VOICE…``: the accent table for the words on stdin (one a line), as JSON on stdout."""
    import argparse
    import json
    import sys

    parser = argparse.ArgumentParser(description="write the accent pronunciation table (needs espeak-ng)")
    parser.add_argument("--accents", nargs="+", required=True, metavar="VOICE")
    args = parser.parse_args(argv)
    words = sorted({w.strip().lower() for w in sys.stdin if valid_word(w.strip().lower())})
    voices = {}
    for voice in args.accents:
        found = espeak_pronunciations(words, voice)
        if len(found) < len(words) // 2:
            print(f"espeak-ng gave too few pronunciations for {voice}; is it installed?", file=sys.stderr)
            return 1
        voices[voice] = {w: found.get(w, "") for w in words}
    json.dump({"format": "teachbot-pronunciations/1", "voices": voices}, sys.stdout, indent=0, sort_keys=True)
    print()
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
