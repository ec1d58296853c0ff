"""Measuring recognition on synthesized speech: the corpus, the clips, the run.

Shared by the threshold sweep (``calibrate.py``) and ``teachbot bench asr``.
Each clip is an espeak-ng sentence at 16 kHz with half a second of lead-in and
tail, a microphone-like noise floor (``signal.MIC_FLOOR_DBFS``, −50 dBFS white noise) or noise at a given
SNR, recognized through the same ``Listener`` path as the microphone.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from teachbot.hardware.audio.base import Recognition
from teachbot.hardware.audio.microphone import EndpointerConfig, Listener, WavFileSource
from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, Clip, add_noise_floor, add_noise_snr, pad, resample
from teachbot.hardware.audio.tts import EspeakSynthesizer, VoiceSpec

CORPUS: dict[str, tuple[str, ...]] = {
    "greeting": ("hello robot", "good morning robot", "good afternoon", "i would like to teach you a task",
                 "please perform the task lay out table for me", "yes", "yes it is", "yes please", "no",
                 "no i do not", "no you are wrong", "it is ready", "what can i say", "show me the task structure",
                 "stop", "stop the robot", "emergency stop", "go to the next teaching and learning stage"),
    "background": ("switch to objects", "switch to tasks", "what objects do you know about",
                   "what do you know about knife", "do you know anything about fork", "tell me its name",
                   "tell me the main color", "its color should be red", "what tasks do you know about",
                   "the task name is pour liquid", "go to the check background knowledge stage"),
    "introduction": ("the task has three steps", "it has two subtasks", "the subtask is a primitive subtask",
                     "there is no hand action", "the involved hand actions are close hand and open hand",
                     "the first subtask is pick up knife", "the second subtask is place knife onto placemat",
                     "the third subtask is place fork onto placemat",
                     "go to its next subtask", "go to the parent subtask", "yes it is"),
    "stepwise": ("the next subtask is grasp knife", "teleoperation system follow me", "stop following me",
                 "first step", "next step"),
    "demonstration": ("teleoperation system follow me", "first step", "next step", "then",
                      "start to pour to right", "stop pouring", "stop following me"),
    "learning": ("pause here", "segmentation move forward", "the last segment should belong to grasp knife"),
    "practice": ("move more left", "move up", "turn more down", "roll right", "move faster", "move slower",
                 "go to the practice task stage"),
}
"""Teacher utterances of every family (reference Appendix A, utterances.md) by the stage they are said in.

"the third subtask is …" was added with the variant of "first" heard as "thirst" (``pronounce.VARIANTS``), so the
cost of that variant to the other ordinals is measured too."""

IN_GRAMMAR: tuple[str, ...] = tuple(dict.fromkeys(s for group in CORPUS.values() for s in group))

OUT_OF_GRAMMAR: tuple[str, ...] = (
    "what is the weather like today", "i like pizza very much", "can you play some music",
    "my brother lives in london", "the train leaves at seven", "please call my mother",
    "this coffee is too hot", "where did i put my keys", "let me think about it for a while",
    "the children are playing outside", "turn on the lights in the kitchen", "how old are you",
    "i forgot my umbrella at home", "the meeting starts in ten minutes", "buy some milk on the way",
    "that movie was really good", "open the window please", "we should leave before it rains",
    "she bought a new car yesterday", "send an email to the team", "the dog is sleeping on the sofa",
    "i need a cup of tea", "tomorrow will be sunny", "read me the news", "do not forget the tickets",
    "knife fork table", "robot robot robot", "the the the", "seven green bottles", "good night everybody",
)
"""Sentences no stage grammar contains: everyday speech and word salad from the vocabulary."""

VOICES: tuple[VoiceSpec, ...] = (
    VoiceSpec("en-us", 150), VoiceSpec("en-us", 185), VoiceSpec("en-gb", 165), VoiceSpec("en-us+f3", 170),
    VoiceSpec("en-gb-x-rp", 200), VoiceSpec("en-us-nyc", 160),
)


CALIBRATION_VOICES: tuple[VoiceSpec, ...] = (VOICES[0], VOICES[2])
"""The voices the rejection threshold is calibrated on; ``teachbot bench asr`` measures on the others."""
BENCH_VOICES: tuple[VoiceSpec, ...] = (VOICES[1], VOICES[3], VOICES[4], VOICES[5])
HELD_OUT_VOICES: tuple[VoiceSpec, ...] = (VoiceSpec("en-us", 140), VoiceSpec("en-gb-scotland", 175))
"""Voices and rates neither the threshold sweep nor any tuning of the grammars, pronunciations or endpointer
looked at: ``teachbot bench asr`` reports them apart (``held_out``), as the check of ``teachbot listen`` on
speech it was not fitted to."""


def default_names() -> list[str]:
    """Names teachbot knows from its bundled data: the example tasks' nodes and the seeded objects."""
    names: list[str] = []
    try:
        tasks = resources.files("teachbot.data").joinpath("tasks")
        for entry in tasks.iterdir():
            if entry.name.endswith(".json"):
                _walk(json.loads(entry.read_text(encoding="utf-8")), names)
    except (FileNotFoundError, ModuleNotFoundError, json.JSONDecodeError):
        pass
    return list(dict.fromkeys(" ".join(n.lower().split()) for n in names))


def _walk(node: dict, out: list[str]) -> None:
    if isinstance(node, dict):
        if isinstance(node.get("name"), str):
            out.append(node["name"])
        for child in node.get("children", []) or []:
            _walk(child, out)
        if "task" in node and isinstance(node["task"], dict):
            _walk(node["task"], out)


@dataclass(frozen=True)
class Condition:
    voice: VoiceSpec
    noise: str  # "floor", or "snrNN": noise at NN dB SNR ("snr20", "snr10") over the floor

    @property
    def label(self) -> str:
        return f"{self.voice.voice}@{self.voice.rate_wpm}/{self.noise}"


@dataclass(frozen=True)
class Trial:
    """One clip's outcome."""

    sentence: str
    stage: str
    in_grammar: bool
    condition: str
    recognition: Recognition
    speech_end_s: float
    detected_s: float | None
    latency_eos_s: float | None

    @property
    def correct(self) -> bool:
        return self.recognition.text == self.sentence


def speech_end(clean: Clip, lead_s: float) -> float:
    """Where the speech of a padded clip really ends (last 10 ms frame within 40 dB of the loudest)."""
    x = clean.samples.astype(np.float64)
    frame = clean.rate // 100
    n = len(x) // frame
    energy = (x[: n * frame].reshape(n, frame) ** 2).mean(axis=1)
    loud = np.nonzero(energy > energy.max() * 1e-4)[0]
    return lead_s + (loud[-1] + 1) * frame / clean.rate if len(loud) else lead_s


def make_clip(text: str, voice: VoiceSpec, noise: str, *, seed: int, lead_s: float = 0.5,
              tail_s: float = 0.8) -> tuple[Clip, float]:
    """A noisy padded clip of ``text`` and the time its speech ends."""
    raw = resample(EspeakSynthesizer(voice).synthesize(text))
    end = speech_end(raw, lead_s)
    clip = pad(raw, lead_s, tail_s)
    if noise.startswith("snr"):
        clip = add_noise_snr(clip, float(noise[3:]), seed=seed)
    clip = add_noise_floor(clip, MIC_FLOOR_DBFS, seed=seed + 1)
    return clip, end


def run_trials(recognizer, grammar_name: str | Callable[[str, bool], str], sentences: Sequence[tuple[str, bool]],
               conditions: Iterable[Condition], *, endpointer: EndpointerConfig | None = None,
               progress: Callable[[str], None] | None = None,
               on_heard: Callable[[str, bool, str, Any], None] | None = None) -> list[Trial]:
    """Synthesize and recognize every sentence under every condition; ``on_heard(text, in_grammar, grammar,
    heard)`` is called after each clip, while the recognizer still holds its utterance (``heard`` ``None`` when
    nothing was detected)."""
    trials: list[Trial] = []
    conditions = list(conditions)
    total = len(conditions) * len(sentences)
    done = 0
    for ci, cond in enumerate(conditions):
        for si, (text, in_grammar) in enumerate(sentences):
            clip, end = make_clip(text, cond.voice, cond.noise, seed=1000 * ci + si)
            gname = grammar_name(text, in_grammar) if callable(grammar_name) else grammar_name
            listener = Listener(recognizer, main_grammar=gname, endpointer=endpointer)
            heard = listener.listen_once(WavFileSource(clip))
            if on_heard is not None:
                on_heard(text, in_grammar, gname, heard)
            if heard is None:
                rec = Recognition(text=None, rejected="no_speech", grammar=gname)
                trials.append(Trial(text, gname, in_grammar, cond.label, rec, end, None, None))
            else:
                rec = heard.recognition
                latency = heard.detected_s - end + rec.timings.finalize_s
                trials.append(Trial(text, gname, in_grammar, cond.label, rec, end, heard.detected_s, latency))
            done += 1
            if progress and (done % 25 == 0 or done == total):
                progress(f"asr: {done}/{total} clips")
    return trials


def stderr_progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


@dataclass
class Summary:
    sentence_accuracy: float
    oog_rejection: float
    n_in: int
    n_oog: int
    per_condition: dict[str, float] = field(default_factory=dict)


def summarize(trials: Sequence[Trial], min_score: float | None = None) -> Summary:
    """Accuracy and rejection if hypotheses under ``min_score`` (ln score per frame) were rejected."""

    def accepted(t: Trial) -> bool:
        r = t.recognition
        if r.text is None:
            return False
        return min_score is None or r.score >= min_score

    ins = [t for t in trials if t.in_grammar]
    oogs = [t for t in trials if not t.in_grammar]
    acc = sum(accepted(t) and t.correct for t in ins) / len(ins) if ins else 0.0
    rej = sum(not accepted(t) for t in oogs) / len(oogs) if oogs else 0.0
    per: dict[str, list[bool]] = {}
    for t in ins:
        per.setdefault(t.condition, []).append(accepted(t) and t.correct)
    return Summary(acc, rej, len(ins), len(oogs), {k: sum(v) / len(v) for k, v in per.items()})


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


@dataclass
class Experiment:
    """Every stage's speech grammar loaded in one recognizer, and the corpus to run through it."""

    grammar: Any
    speech: Any
    recognizer: Any
    sentences: list[tuple[str, bool]]
    stage_of: dict[tuple[str, bool], str]

    @classmethod
    def build(cls, *, min_score: float | None = None, per_stage: int | None = None,
              oog: int | None = None, config: Any = None,
              stage_families: dict[str, frozenset[str]] | None = None) -> "Experiment":
        """``config``: a ``PocketSphinxConfig`` (its ``min_score`` wins over ``min_score``); ``stage_families``:
        the families each stage takes (``stages.machine.accepted_families``), which the stage grammars cover."""
        from teachbot.grammar import load_grammar
        from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
        from teachbot.speech.understanding import SpeechInput

        grammar = load_grammar()
        if stage_families is not None:
            grammar.stage_families = dict(stage_families)
        recognizer = PocketSphinxRecognizer(config or PocketSphinxConfig(min_score=min_score))
        speech = SpeechInput(grammar, recognizer, names=default_names())
        sentences: list[tuple[str, bool]] = []
        stage_of: dict[tuple[str, bool], str] = {}
        for stage, group in CORPUS.items():
            speech.set_stage(stage)
            for text in group[:per_stage]:
                key = (text, True)
                if key not in stage_of:
                    sentences.append(key)
                    stage_of[key] = speech.grammar_name(stage)
        stages = list(CORPUS)
        for i, text in enumerate(OUT_OF_GRAMMAR[:oog]):
            key = (text, False)
            sentences.append(key)
            stage_of[key] = speech.grammar_name(stages[i % len(stages)])
        return cls(grammar, speech, recognizer, sentences, stage_of)

    def run(self, conditions: Iterable[Condition], progress: Callable[[str], None] | None = None,
            on_heard: Callable[[str, bool, str, Any], None] | None = None) -> list[Trial]:
        return run_trials(self.recognizer, lambda text, ig: self.stage_of[(text, ig)], self.sentences, conditions,
                          progress=progress, on_heard=on_heard)

    def intent(self, text: str | None) -> str:
        from teachbot.speech.understanding import describe_intent

        if text is None:
            return "none"
        return describe_intent(self.grammar.parse(text))


def sweep(trials: Sequence[Trial], intent_of: Callable[[str | None], str],
          thresholds: Sequence[float], contested: Sequence[float] | None = None) -> list[dict[str, float]]:
    """Intent accuracy, sentence accuracy and out-of-grammar rejection for each score threshold, and the
    rejection of the voice (``Condition.label`` before the "/") that rejects least.

    ``contested``: thresholds for contested hypotheses (``Recognition.contested``), swept against every one of
    ``thresholds`` (the higher of the pair applies to a contested hypothesis); without it both are the same.
    """
    expected = {t.sentence: intent_of(t.sentence) for t in trials if t.in_grammar}
    got: dict[str | None, str] = {}
    ins = [t for t in trials if t.in_grammar]
    oogs = [t for t in trials if not t.in_grammar]
    pairs = [(float("-inf"), float("-inf"))]
    pairs += [(thr, thr) for thr in thresholds] if contested is None else \
        [(thr, c) for thr in thresholds for c in contested]
    rows = []
    for thr, cthr in pairs:
        def accepted(t: Trial, thr: float = thr, cthr: float = cthr) -> bool:
            r = t.recognition
            return r.text is not None and r.score >= (max(thr, cthr) if r.contested else thr)

        intent_ok = 0
        for t in ins:
            if accepted(t):
                key = t.recognition.text
                if key not in got:
                    got[key] = intent_of(key)
                intent_ok += got[key] == expected[t.sentence]
        by_voice: dict[str, list[bool]] = {}
        for t in oogs:
            by_voice.setdefault(t.condition.split("/")[0], []).append(not accepted(t))
        rows.append({
            "threshold": thr,
            "contested_threshold": cthr,
            "intent_accuracy": intent_ok / len(ins) if ins else 0.0,
            "sentence_accuracy": sum(accepted(t) and t.correct for t in ins) / len(ins) if ins else 0.0,
            "oog_rejection": sum(not accepted(t) for t in oogs) / len(oogs) if oogs else 0.0,
            "worst_voice_rejection": min(sum(v) / len(v) for v in by_voice.values()) if by_voice else 0.0,
        })
    return rows
