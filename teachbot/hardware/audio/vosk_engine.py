"""Vosk (Kaldi) recognizer, used only when the teacher has a model: ``--vosk-model PATH`` or TEACHBOT_VOSK_MODEL.

No English Vosk model can be downloaded on the machines teachbot is built on,
so this engine is exercised up to the model call; a missing or incomplete model
gives one clear sentence. The grammar is the same JSGF text the PocketSphinx
engine gets: Vosk receives its sentences (or, for a large grammar, its words)
as a phrase list, and the result is checked against the grammar's finite-state
form so that only in-grammar word sequences are accepted.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterable, Mapping

from teachbot.hardware.audio.base import AudioError, AudioUnavailable, Recognition, Timings
from teachbot.hardware.audio.jsgf_sentences import sentences
from teachbot.hardware.audio.pocketsphinx_engine import jsgf_words
from teachbot.hardware.audio.signal import SAMPLE_RATE

ENV_VAR = "TEACHBOT_VOSK_MODEL"
MAX_PHRASES = 2000


def vosk_model_path(option: str | None = None, environ: Mapping[str, str] | None = None) -> Path | None:
    """The model folder named by the option, else by TEACHBOT_VOSK_MODEL, else ``None``."""
    environ = os.environ if environ is None else environ
    value = option or environ.get(ENV_VAR) or None
    return Path(value).expanduser() if value else None


def check_model_dir(path: Path) -> None:
    """Raise ``AudioUnavailable`` naming what is wrong with a Vosk model folder."""
    if not path.exists():
        raise AudioUnavailable(f"no Vosk model at {path} (download one from alphacephei.com/vosk/models "
                               f"and give its folder with --vosk-model or {ENV_VAR}).")
    if not path.is_dir():
        raise AudioUnavailable(f"{path} is a file; a Vosk model is a folder (unpack the model's zip file).")
    if not any((path / p).exists() for p in ("am/final.mdl", "final.mdl")):
        raise AudioUnavailable(f"{path} is not a Vosk model folder (it has no am/final.mdl).")
    graph = path / "graph"
    if not ((graph / "HCLr.fst").exists() and (graph / "Gr.fst").exists()):
        raise AudioUnavailable(f"the Vosk model at {path} cannot use a grammar (it lacks graph/HCLr.fst and "
                               "graph/Gr.fst; use one of the small models).")


@dataclass(frozen=True)
class VoskConfig:
    model_path: Path
    min_confidence: float | None = 0.5


class VoskRecognizer:
    """Grammar-restricted Vosk recognition; ``model_factory``/``recognizer_factory`` replace vosk in tests."""

    sample_rate = SAMPLE_RATE

    def __init__(self, config: VoskConfig, *, model_factory: Callable[[str], object] | None = None,
                 recognizer_factory: Callable[[object, float, str], object] | None = None) -> None:
        self.config = config
        path = Path(config.model_path)
        if model_factory is None or recognizer_factory is None:
            check_model_dir(path)
            try:
                import vosk
            except ImportError:
                raise AudioUnavailable("the Vosk engine needs the Python package vosk (pip install vosk).") from None
            vosk.SetLogLevel(-1)
            model_factory = model_factory or (lambda p: vosk.Model(model_path=p))
            recognizer_factory = recognizer_factory or (lambda m, rate, g: vosk.KaldiRecognizer(m, rate, g))
        try:
            self._model = model_factory(str(path))
        except Exception as exc:
            raise AudioUnavailable(f"Vosk could not load the model at {path} ({' '.join(str(exc).split())}).") \
                from None
        self._make_rec = recognizer_factory
        self._grammars: dict[str, str] = {}
        self._phrases: dict[str, list[str]] = {}
        self._fsgs: dict[str, object] = {}
        self._active: str | None = None
        self._rec = None
        self._decode_s = 0.0
        self._samples = 0

    def add_words(self, words: Iterable[str]) -> list[str]:
        """Vosk models carry their own lexicon; words outside it come back as [unk] and are rejected."""
        return []

    def set_grammar(self, jsgf: str, name: str = "main") -> None:
        found = sentences(jsgf, limit=MAX_PHRASES + 1)
        if 0 < len(found) <= MAX_PHRASES:
            phrases = found
        else:  # too many sentences: the words, in any order, and the grammar check afterwards
            phrases = jsgf_words(jsgf)
        self._grammars[name] = jsgf
        self._phrases[name] = phrases + ["[unk]"]
        self._fsgs[name] = _fsg_from_jsgf(jsgf)
        if self._active is None:
            self._active = name

    def phrase_list(self, name: str | None = None) -> list[str]:
        return list(self._phrases[name or self._active or ""])

    def use(self, name: str) -> None:
        if name not in self._grammars:
            raise AudioError(f"no speech grammar named '{name}' is loaded.")
        self._active = name

    @property
    def active_grammar(self) -> str:
        return self._active or ""

    def accepts(self, words: str, name: str | None = None) -> bool:
        fsg = self._fsgs.get(name or self._active or "")
        return bool(fsg is not None and words and fsg.accept(words))

    def start(self) -> None:
        if self._active is None:
            raise AudioError("no speech grammar is loaded; call set_grammar first.")
        self._rec = self._make_rec(self._model, float(SAMPLE_RATE), json.dumps(self._phrases[self._active]))
        if hasattr(self._rec, "SetWords"):
            self._rec.SetWords(True)
        self._decode_s = 0.0
        self._samples = 0

    def feed(self, data: bytes) -> None:
        if self._rec is None:
            self.start()
        t0 = time.perf_counter()
        self._rec.AcceptWaveform(data)
        self._decode_s += time.perf_counter() - t0
        self._samples += len(data) // 2

    def finish(self) -> Recognition:
        t0 = time.perf_counter()
        if self._rec is None:
            self.start()
        raw = json.loads(self._rec.FinalResult() or "{}")
        self._rec = None
        result = self._judge(raw)
        timings = Timings(audio_s=self._samples / SAMPLE_RATE, decode_s=self._decode_s,
                          finalize_s=time.perf_counter() - t0)
        return replace(result, timings=timings)

    def recognize(self, data: bytes) -> Recognition:
        self.start()
        self.feed(data)
        return self.finish()

    def _judge(self, raw: dict) -> Recognition:
        grammar = self._active or ""
        text = " ".join(str(raw.get("text", "")).lower().split())
        if not text:
            return Recognition(text=None, rejected="no_hypothesis", grammar=grammar)
        confs = [float(w.get("conf", 1.0)) for w in raw.get("result", []) if isinstance(w, dict)]
        score = sum(confs) / len(confs) if confs else 1.0
        if "[unk]" in text.split() or not self.accepts(text, grammar):
            return Recognition(text=None, score=score, hypothesis=text, rejected="grammar", grammar=grammar)
        if self.config.min_confidence is not None and score < self.config.min_confidence:
            return Recognition(text=None, score=score, hypothesis=text, rejected="low_score", grammar=grammar)
        return Recognition(text=text, score=score, hypothesis=text, grammar=grammar)


def _fsg_from_jsgf(jsgf: str):
    """The grammar as a PocketSphinx finite-state model, to check Vosk's word sequences."""
    try:
        from pocketsphinx import Jsgf, LogMath
    except ImportError:
        raise AudioUnavailable("checking Vosk results needs the Python package pocketsphinx.") from None
    with tempfile.TemporaryDirectory(prefix="teachbot-jsgf-") as tmp:
        path = Path(tmp) / "grammar.gram"
        path.write_text(jsgf, encoding="utf-8")
        try:
            parsed = Jsgf(str(path))
        except ValueError as exc:
            raise AudioError(f"the speech grammar is not valid JSGF ({exc}).") from None
        public = None
        for line in jsgf.splitlines():
            line = line.strip()
            if line.startswith("public <"):
                public = line[len("public <"):line.index(">")]
                break
        if public is None:
            raise AudioError("the speech grammar has no public rule.")
        rule = parsed.get_rule(f"{parsed.get_name()}.{public}")
        return parsed.build_fsg(rule, LogMath(), 7.5)
