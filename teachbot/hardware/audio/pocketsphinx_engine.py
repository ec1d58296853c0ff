"""PocketSphinx recognizer driven by JSGF grammars (pip ``pocketsphinx``; the wheel ships US English).

Rejection, in order: the engine proposes nothing; the proposal is a partial path
the grammar does not accept; ln(acoustic score) per 10 ms frame of the whole
path (words, and the pauses and fillers around them: ``PocketSphinxConfig.score_span``)
is under the threshold for the utterance's SNR (``min_score_by_snr``, interpolated; ``min_score`` where the SNR
is unknown or no anchors are given), or, when ``min_score_contested`` is set, under that
stricter threshold when the N-best list holds another word sequence. The
thresholds come from the measured sweep in ``teachbot/bench/asr_calibration.py``
(see ``DEFAULT_MIN_SCORE``).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from teachbot.hardware.audio.base import AudioError, AudioUnavailable, Recognition, Timings
from teachbot.hardware.audio.denoise import DenoiseConfig, NoiseSuppressor
from teachbot.hardware.audio.noise_compensation import NOISE_SECONDS
from teachbot.hardware.audio.pronounce import VARIANTS, Pronouncer, valid_word
from teachbot.hardware.audio.signal import SAMPLE_RATE, LevelMeter

FRAME_S = 0.01
"""PocketSphinx computes one feature frame per 10 ms."""

DEFAULT_MIN_SCORE = -0.0031
"""ln(acoustic score) per frame of the utterance's path under which a hypothesis is rejected.

Calibrated by ``python -m teachbot.bench.asr_calibration --quick`` on the calibration voices only
(``speech.evaluation.CALIBRATION_VOICES``: espeak-ng en-us@150 and en-gb@165, noise floor and 20 dB SNR, the
fixed corpus and its out-of-grammar sentences) with the stage grammars generated from the typed grammar; the
sweep's figures are in ``teachbot.bench.asr_calibration.CALIBRATION``. Never tuned on the held-out set of
``teachbot bench asr``.
"""

DEFAULT_MIN_SCORE_BY_SNR: tuple[tuple[float, float], ...] = ((13.4, -0.0018), (23.8, -0.0031), (33.3, -0.0034))
"""(SNR dB as ``Recognition.snr_db`` measures it, threshold): chosen by ``asr_calibration.choose_by_snr`` on the
calibration voices only (espeak-ng en-us@150 and en-gb@165, the fixed corpus and its out-of-grammar sentences,
noise floor, 20 dB and 10 dB SNR: 522 clips), for each noise condition the most accurate threshold rejecting 95 %
of its out-of-grammar clips, at the median SNR measured on its clips (13.4, 23.8 and 33.3 dB; 5th to 95th
percentiles 11.6-14.2, 22.9-24.2, 31.5-34.5). First chosen without the overheard-speech rule: (13.4, -0.0018),
(23.8, -0.0031), (33.3, -0.0031); over those clips intent 0.754, rejection 0.950 (floor 0.851 / 0.950, 20 dB
0.860 / 0.950, 10 dB 0.553 / 0.950), where ``DEFAULT_MIN_SCORE`` alone gave 10 dB 0.737 / 0.300: noise fits the
silence and filler models so well that every path's score per frame rises with it. Chosen again with the rule on
(``DEFAULT_MAX_SPEECH_OUTSIDE_WORDS``; 2026-12-24, ``python -m teachbot.bench.asr_calibration --quick --noises
floor,snr20,snr10``): the rule alone refuses 58 % of the out-of-grammar clips, so the quiet condition's threshold
can pass more (-0.0031 -> -0.0034); 20 and 10 dB stay."""

ENROLLED_MIN_SCORE_BY_SNR: tuple[tuple[float, float], ...] = ((13.4, -0.0016), (23.8, -0.0030), (33.3, -0.0031))
"""The same choice for a recognizer with a voice profile (``teachbot enroll``), whose scores are higher for all
speech, out-of-grammar speech too: each calibration voice enrolled in each noise condition (the room it is then
heard in) and heard with that profile (2026-12-24, ``python -m teachbot.bench.asr_calibration --quick --noises
floor,snr20,snr10 --enrolled``). Stricter than ``DEFAULT_MIN_SCORE_BY_SNR`` at every anchor (-0.0018, -0.0031,
-0.0034). Enrolled in quiet only, the same sweep chose -0.0017, -0.0030, -0.0033."""

DEFAULT_MIN_SCORE_CONTESTED: float | None = None
"""The threshold for a contested hypothesis (another word sequence among the first ``NBEST`` of the lattice),
``None``: none. Swept with ``DEFAULT_MIN_SCORE`` (``calibrate.CALIBRATION``): with the utterance score
(``PocketSphinxConfig.score_span``) no contested threshold did better than the single one, and reading the
N-best list costs ~0.15 s after the last sample with the wider word-exit beam, so it is off."""

ACCENT_VOICES = ("en-gb", "en-us-nyc")
"""A British and a New York voice of espeak-ng: their pronunciations of the grammar words become variants.
Measured on the calibration sweep's six voices, in-grammar sentences without threshold (wbeam 1e-40, silprob
5e-4): intent 0.959 -> 0.972, misrecognized 29 -> 19 of 684 clips ("move up" heard as "move left", "the
first subtask" as "the fourth subtask", "last segment" as "next segment" all gone); decoding as fast."""

DEFAULT_MIN_WORD_SHARE = 0.2
"""Measured on calibration material only: every hypothesis of the calibration sweep's in-grammar clips (espeak-ng
en-us@150, en-gb@165, floor and 20 dB SNR, 228 clips) had its words over at least 0.38 of the utterance ("then",
"stop", "yes", "no" the lowest); every one of 52 hypotheses on two minutes of swelling brown noise at -30 dBFS
(a calibration noise, not the benchmark's pink one) at most 0.062. 0.2 lies between, with room on both sides."""

DEFAULT_MAX_SPEECH_OUTSIDE_WORDS = 0.012
"""Chosen on calibration material only (``python -m teachbot.bench.asr_overheard``, ``asr_overheard.MEASURED``):
in-grammar clips of the calibration voices heard right leave at most 0.0047 of their frames as loud speech outside
the words (none at the floor and 20 dB SNR); of 18 utterances of calibration babble (three espeak-ng talkers at
once) taken for an intent, 17 leave at least 0.0315 and one none at all; 0.012 is the geometric mean of 0.0047 and
0.0315."""

CMN_INIT = "50.57,-11.00,-5.59,0.36,-5.50,-0.40,0.06,-9.24,-5.63,-5.48,2.61,0.76,-4.77"
"""The cepstral mean a fresh decoder starts from: that of 130 s of the calibration voices' speech (espeak-ng
en-us@150 and en-gb@165, every third sentence of ``evaluation.CORPUS``, -50 dBFS floor), read with
``Decoder.get_cmn`` after priming. The model's own start (40,3,-1,0,…) is so far from it that the first utterances
of a fresh listener were misheard ("hello robot" and "stop the robot" both as "affirmative" through the greeting
grammar made from the typed grammar); live, the mean then follows the speaker."""

NBEST = 10
"""How many N-best entries are looked at for a competing word sequence."""

_JSGF_TOKEN = re.compile(r"<[^>]*>|\"[^\"]*\"|[A-Za-z0-9'\-_.]+")
_JSGF_KEYWORDS = {"grammar", "public", "import", "jsgf", "v1.0"}


def jsgf_words(jsgf: str) -> list[str]:
    """The words (terminals) a JSGF text uses, in order of first appearance."""
    body = re.sub(r"//[^\n]*|/\*.*?\*/", " ", jsgf, flags=re.S)
    body = re.sub(r"#JSGF[^;]*;", " ", body)
    body = re.sub(r"\bgrammar\s+[^;]*;", " ", body)
    body = re.sub(r"\bimport\s+[^;]*;", " ", body)
    body = re.sub(r"\{[^}]*\}|/[0-9.eE+-]+/", " ", body)  # tags and weights
    seen: dict[str, None] = {}
    for tok in _JSGF_TOKEN.findall(body):
        if tok.startswith("<") or tok.lower() in _JSGF_KEYWORDS:
            continue
        tok = tok.strip('"')
        for w in tok.split():
            seen.setdefault(w, None)
    return list(seen)


@dataclass(frozen=True)
class PocketSphinxConfig:
    """Construction options. ``extra_words``: word → ARPABET, added to the dictionary first."""

    min_score: float | None = DEFAULT_MIN_SCORE
    min_score_contested: float | None = DEFAULT_MIN_SCORE_CONTESTED
    """Applies (with ``min_score``, the higher wins) when the N-best list holds another word sequence; ``None``
    or ``min_score=None`` turns it off. ``Recognition.contested`` is looked up only for a score between the two
    thresholds (elsewhere it cannot change the outcome and is left False), and always when ``min_score`` is
    ``None`` (calibration)."""
    extra_words: Mapping[str, str] = field(default_factory=dict)
    hmm: str | None = None
    dictionary: str | None = None
    beam: float | None = None
    wbeam: float | None = 1e-34
    """Word-exit beam (PocketSphinx's default is 7e-29). At the default the search lost every path through
    the grammar on some clips ("it has two subtasks" at 20 dB SNR: no hypothesis at all); 1e-40 was chosen for
    the hand-written strict grammars (calibration sweep: intent without threshold 0.943 -> 0.958). On the stage
    grammars generated from the typed grammar (far more sentences) 1e-40 decoded at 0.2 to 0.5 times real time
    of processor time at load ~8 and 1e-34 at 0.08 to 0.2, with the same words on ten of eleven development
    clips (en-us+m3@160, en-gb@185; not the calibration's voices, not the benchmark's held-out ones)."""
    silprob: float | None = 5e-4
    """Probability of a silence between two words (PocketSphinx's default is 5e-3). Out-of-grammar speech
    fitted to a short sentence leaves the words it cannot match to pauses inside it; fewer pauses: measured
    rejection at the same intent accuracy +0.3 to +1.4 points on the calibration sweep."""
    topn: int | None = 16
    """Gaussians computed per mixture and frame (PocketSphinx's default is 4). 16 measured on
    ``teachbot bench asr``: intent without threshold 0.906 -> 0.922 (first variant aside); real-time factor 0.213
    at load ~4 with it, 0.217 at load ~6.8 without (the shared cores' load decides that figure)."""
    use_espeak_for_new_words: bool = True
    garbage_weight: float | None = None
    """When set, every grammar gets a competing loop of single phones (a garbage model) entered with this JSGF
    weight against 1 for the grammar; a hypothesis through the loop is out of grammar (``rejected="grammar"``)."""
    voice_profile: str | None = None
    """A teacher's voice profile (``teachbot enroll``): an MLLR transform PocketSphinx applies to the model's
    means when it loads them (``speaker_adaptation``). A file that is not one is refused with one sentence."""
    decoder_options: Mapping[str, object] = field(default_factory=dict)
    """More PocketSphinx options by name (``{"fsgusefiller": False}``), for experiments and calibration."""
    nbest_when_unjudged: bool = False
    """Read the N-best list for ``Recognition.contested`` when there is no threshold at all (a contested-threshold
    sweep); off by default: on the stage grammars generated from the typed grammar the lattice makes it cost
    seconds per clip, and no contested threshold has ever beaten the single one (``asr_calibration.CALIBRATION``)."""
    bestpath: bool = False
    """A lattice best-path pass after the Viterbi search: seconds on large grammars, no gain measured."""
    variants: Mapping[str, tuple[str, ...]] = field(default_factory=lambda: dict(VARIANTS))
    """Alternative pronunciations (word → ARPABET strings) added beside the dictionary's before any grammar
    is loaded (``pronounce.VARIANTS`` by default; ``{}`` for none)."""
    score_span: str = "utterance"
    """What ``Recognition.score`` averages ln(acoustic score) over: ``"utterance"``, every frame of the path
    (words, and the silences and fillers before, between and after them), or ``"words"``, the words' frames
    only. Out-of-grammar speech decoded through a strict grammar leaves what does not fit to silence or filler
    segments between and after the words (their frames score far worse than real silence), which ``"words"``
    does not see: on the calibration sweep ``"utterance"`` kept intent accuracy at the no-threshold level while
    rejecting 90 % (``calibrate.CALIBRATION``)."""
    min_word_share: float | None = DEFAULT_MIN_WORD_SHARE
    """Reject a hypothesis whose words take less than this share of the utterance's frames (the rest silence and
    fillers): noise that the endpointer takes for speech is decoded as one short word ("bye", "no") in seconds of
    filler, and scores better per frame than speech does (see ``DEFAULT_MIN_WORD_SHARE``). ``None``: off."""
    max_speech_outside_words: float | None = DEFAULT_MAX_SPEECH_OUTSIDE_WORDS
    """Reject a hypothesis when more than this share of the utterance's frames is loud speech outside its words
    (``Recognition.speech_outside_words``): one speaker's sentence leaves only pauses and the background outside
    its words, several people talking at once leave speech there that the grammar's path had to call filler.
    ``None``: off."""
    loud_within_db: float = 6.0
    """A frame is loud when its power is within this many dB of the utterance's speech level (the mean power of
    its loudest 30 % of frames, as ``signal.LevelMeter.snr_db`` takes it)."""
    cmn_init: str | None = CMN_INIT
    """Initial cepstral mean (PocketSphinx's ``cmninit``); ``None``: the model's own."""
    minimal_graph: bool = True
    """Search each grammar as its minimal deterministic word graph (``fsg.py``) rather than PocketSphinx's own
    conversion of the JSGF, which copies every rule at every reference: the same sentences, a tenth of the
    transitions on the stage grammars generated from the typed grammar."""
    accent_voices: tuple[str, ...] = ACCENT_VOICES
    """espeak-ng voices whose pronunciation of every grammar word is added as a variant where it differs from
    the dictionary's (``pronounce.espeak_pronunciations``): accents the US dictionary lacks (non-rhotic "pour"
    P AO, "tasks" T AA S K S, New York "first" F OY S T). Empty: none."""
    min_score_by_snr: tuple[tuple[float, float], ...] = DEFAULT_MIN_SCORE_BY_SNR
    """(SNR dB, threshold) anchors: where the utterance's SNR (``Recognition.snr_db``) is known, the threshold
    is interpolated between them (held at the ends) instead of ``min_score``. Noise raises every path's score per
    frame (the noise fits the silence and filler models well), so one threshold passes nearly everything at
    10 dB SNR and rejects good speech in a quiet room. Empty: ``min_score`` everywhere."""
    denoise: DenoiseConfig | None = None
    """Short-time Wiener noise suppression of the audio before the decoder (``denoise.NoiseSuppressor``; it leaves
    audio whose noise is as quiet as a microphone's floor alone). ``None``: off, the default: on the calibration
    clips at 10 dB SNR it cost intent accuracy (0.737 -> 0.693 without threshold; ``asr_calibration.CALIBRATION``)."""
    noise_compensation: bool = False
    """Decode each utterance with the model compensated for its background noise (``noise_compensation``: PMC on
    the static cepstra, the noise taken from the pre-roll's quiet frames; one model per noise level, kept for the
    next utterances). Not with a voice profile, whose transform was estimated on the model as it is. Off by
    default: on the calibration voices it gained at 20 dB and lost at 10 dB (``noise_compensation.MEASURED``)."""
    phone_loop: bool = False
    """Score against a free phone loop decoded alongside (the best any phone sequence fits the audio):
    ``score`` becomes grammar words' ln score per frame minus the phone loop's. Off by default: with the strict
    grammars of ``phrases.py`` it separates in- from out-of-grammar speech no better than the plain score
    (intent / rejection 0.866 / 0.908 at the best threshold either way, en-us@185 and en-gb-x-rp@200) and it
    quadruples the decoding time (RTF 0.24 against 0.055, load ~3 on 2 cores)."""

    @classmethod
    def calibrated(cls, voice_profile: str | None = None) -> "PocketSphinxConfig":
        """The calibrated thresholds by the utterance's SNR: with a voice profile, those chosen on the calibration
        voices enrolled (``ENROLLED_MIN_SCORE_BY_SNR``), else ``DEFAULT_MIN_SCORE_BY_SNR``."""
        anchors = ENROLLED_MIN_SCORE_BY_SNR if voice_profile else DEFAULT_MIN_SCORE_BY_SNR
        return cls(min_score=DEFAULT_MIN_SCORE, min_score_by_snr=anchors, voice_profile=voice_profile)


class PocketSphinxRecognizer:
    """The default recognizer. Not thread-safe: one listener owns it."""

    sample_rate = SAMPLE_RATE

    def __init__(self, config: PocketSphinxConfig | None = None) -> None:
        self.config = config or PocketSphinxConfig()
        try:
            import pocketsphinx
        except ImportError:
            raise AudioUnavailable("speech recognition needs the Python package pocketsphinx "
                                   "(pip install pocketsphinx).") from None
        kwargs: dict = {"lm": None, "loglevel": "FATAL", "samprate": SAMPLE_RATE, "bestpath": self.config.bestpath}
        if self.config.hmm:
            kwargs["hmm"] = self.config.hmm
        if self.config.dictionary:
            kwargs["dict"] = self.config.dictionary
        if self.config.beam is not None:
            kwargs["beam"] = self.config.beam
        if self.config.topn is not None:
            kwargs["topn"] = self.config.topn
        if self.config.wbeam is not None:
            kwargs["wbeam"] = self.config.wbeam
        if self.config.silprob is not None:
            kwargs["silprob"] = self.config.silprob
        if self.config.cmn_init:
            kwargs["cmninit"] = self.config.cmn_init
        if self.config.voice_profile:
            from teachbot.hardware.audio.speaker_adaptation import AdaptationError, read_transform

            try:
                read_transform(self.config.voice_profile)
            except AdaptationError as exc:
                raise AudioUnavailable(str(exc)) from None
            kwargs["mllr"] = str(self.config.voice_profile)
        kwargs.update(self.config.decoder_options)
        try:
            self._decoder = pocketsphinx.Decoder(**kwargs)
        except (RuntimeError, ValueError) as exc:
            raise AudioUnavailable(f"PocketSphinx could not start ({exc}).") from None
        self._phones = None
        if self.config.phone_loop:
            phone_kwargs = {k: v for k, v in kwargs.items() if k != "dict"}
            phone_kwargs["allphone"] = pocketsphinx.get_model_path("en-us/en-us-phone.lm.bin")
            try:
                self._phones = pocketsphinx.Decoder(**phone_kwargs)
            except (RuntimeError, ValueError) as exc:
                raise AudioUnavailable(f"PocketSphinx's phone loop could not start ({exc}).") from None
        self._kwargs = kwargs
        self._level: int | None = None  # the noise level the current decoder's model is compensated for
        self._decoders: dict[int | None, object] = {None: self._decoder}  # by level, the current one last
        self._pending: bytearray | None = None  # an utterance's start, held until its noise is known
        self._compensator = None
        if self.config.noise_compensation and not self.config.voice_profile:
            self._compensator = self._noise_compensator()
        self._meter = LevelMeter(SAMPLE_RATE)
        self._suppressor = NoiseSuppressor(self.config.denoise) if self.config.denoise is not None else None
        self._pronouncer = Pronouncer(lookup=lambda word: self._decoder.lookup_word(word), use_espeak=self.config.use_espeak_for_new_words)
        self._grammars: dict[str, str] = {}
        self._fsgs: dict[str, object] = {}
        self._graphs: dict[str, object] = {}
        self._active: str | None = None
        self._in_utt = False
        self._decode_s = 0.0
        self._samples = 0
        self._utt_audio = bytearray()  # the current utterance's audio, for ``redecode`` (at most REDECODE_MAX_S)
        self._utt_overflow = False
        self._cmn_at_start: str | None = None
        self.added_words: dict[str, tuple[str, str]] = {}
        self._variants: dict[str, list[str]] = {}
        self._accented: set[str] = set()
        if self.config.extra_words:
            for word, phones in self.config.extra_words.items():
                self._add(word.lower(), phones, "given")
        for word, variants in self.config.variants.items():
            self.add_variants(word, variants)

    # dictionary ---------------------------------------------------------------------------------
    def lookup(self, word: str) -> str | None:
        return self._decoder.lookup_word(word.lower())

    def add_words(self, words: Iterable[str]) -> list[str]:
        """Give every word a pronunciation; returns the words that were missing and are now added."""
        added = []
        for word in words:
            word = word.lower()
            if not valid_word(word):
                raise AudioError(f"'{word}' cannot be a word of a speech grammar (letters, digits and "
                                 "apostrophes only).")
            if self._decoder.lookup_word(word) is not None:
                continue
            phones, source = self._pronouncer.pronounce(word)
            self._add(word, phones, source)
            added.append(word)
        return added

    def add_variants(self, word: str, variants: Iterable[str]) -> None:
        """More pronunciations of ``word`` beside its own (added first if the dictionary lacks it).

        They are named ``word(21)``, ``word(22)``…: the bundled dictionary's own variants stop at ``(4)``, and
        PocketSphinx 5.1 must never be asked to add a name it has (a failed ``add_word`` corrupts its
        dictionary: the next grammar load never returns)."""
        word = word.lower()
        self.add_words([word])
        taken = self._variants.setdefault(word, [])
        own = {self._decoder.lookup_word(word)} | {self._decoder.lookup_word(f"{word}({k})") for k in range(2, 10)}
        for phones in variants:
            phones = " ".join(phones.upper().split())
            if phones in taken or phones in own:  # the dictionary's own pronunciations are there already
                continue
            self._add(f"{word}({21 + len(taken)})", phones, "variant")
            taken.append(phones)

    def _add_accents(self, words: Iterable[str]) -> None:
        """Variants from ``config.accent_voices`` for the words not seen yet (one espeak-ng run per voice)."""
        from teachbot.hardware.audio.pronounce import accent_pronunciations

        fresh = [w.lower() for w in words if w.lower() not in self._accented]
        self._accented.update(fresh)
        for voice in self.config.accent_voices:
            for word, phones in accent_pronunciations(fresh, voice).items():
                self.add_variants(word, [phones])

    def add_word(self, word: str, phones: str) -> None:
        """Add (or override) one pronunciation, e.g. a learned name spoken differently."""
        self._add(word.lower(), phones, "given")

    def _add(self, word: str, phones: str, source: str) -> None:
        phones = " ".join(phones.upper().split())
        try:
            self._decoder.add_word(word, phones, True)
        except RuntimeError:
            raise AudioError(f"could not add the pronunciation '{phones}' for '{word}' "
                             "(phones must be ARPABET, e.g. 'T EH L IY').") from None
        self.added_words[word] = (phones, source)
        self._decoders = {self._level: self._decoder}  # the others lack it: built again when needed

    # grammars ----------------------------------------------------------------------------------
    def set_grammar(self, jsgf: str, name: str = "main") -> None:
        """Load (or replace) a named JSGF grammar; words it lacks are added first. The first becomes active."""
        words = jsgf_words(jsgf)
        self.add_words(words)
        if self.config.accent_voices:
            self._add_accents(words)
        if self.config.garbage_weight is not None:
            jsgf = self._with_garbage(jsgf)
        if self._in_utt:
            raise AudioError("cannot change a grammar in the middle of an utterance.")
        try:
            if name in self._grammars:
                self._decoder.remove_search(name)
            self._decoder.add_jsgf_string(name, jsgf)
        except (RuntimeError, ValueError) as exc:
            raise AudioError(f"PocketSphinx rejected the speech grammar '{name}' ({exc}); "
                             "is it valid JSGF?") from None
        fsg = self._decoder.get_fsg(name)
        if self.config.minimal_graph:
            fsg = self._minimal(name, fsg)
        self._grammars[name] = jsgf
        self._fsgs[name] = fsg
        self._decoders = {self._level: self._decoder}
        if self._active is None or self._active == name:
            self.use(name)

    def _minimal(self, name: str, fsg):
        """The grammar searched as its minimal deterministic word graph (``fsg.py``): the same sentences."""
        import os
        import tempfile

        from teachbot.hardware.audio.fsg import minimal_graph

        with tempfile.TemporaryDirectory(prefix="teachbot-fsg-") as tmp:
            path = os.path.join(tmp, "grammar.fsg")
            fsg.writefile(path)
            with open(path, encoding="utf-8") as handle:
                graph = minimal_graph(handle.read())
        if not graph.arcs:
            return fsg
        self._graphs[name] = graph
        final, transitions = graph.fsg_transitions()
        try:
            small = self._decoder.create_fsg(name, start_state=graph.start, final_state=final,
                                             transitions=transitions)
            self._decoder.remove_search(name)
            self._decoder.add_fsg(name, small)
        except (RuntimeError, ValueError) as exc:
            raise AudioError(f"PocketSphinx could not load the word graph of the speech grammar '{name}' "
                             f"({exc}).") from None
        return small

    def _with_garbage(self, jsgf: str) -> str:
        for phone in GARBAGE_PHONES:
            word = GARBAGE_PREFIX + phone.lower()
            if word not in self.added_words:
                self._add(word, phone, "garbage")
        m = re.search(r"public\s+<([^>]+)>", jsgf)
        if m is None:
            return jsgf
        top = m.group(1)
        body = jsgf[:m.start()] + jsgf[m.start() + len("public"):].lstrip()
        loop = " | ".join(GARBAGE_PREFIX + p.lower() for p in GARBAGE_PHONES)
        return (body.rstrip() + f"\npublic <zz_top> = /1/ <{top}> | /{self.config.garbage_weight:g}/ <zz_garbage>;\n"
                f"<zz_garbage> = (<zz_phone>)+;\n<zz_phone> = {loop};\n")

    def word_graph(self, name: str | None = None):
        """The word graph searched for a grammar (``fsg.WordGraph``; ``None`` without ``minimal_graph``)."""
        return self._graphs.get(name or self._active or "")

    def use(self, name: str) -> None:
        if name not in self._grammars:
            raise AudioError(f"no speech grammar named '{name}' is loaded.")
        if self._in_utt:
            raise AudioError("cannot switch grammars in the middle of an utterance.")
        self._decoder.activate_search(name)
        self._active = name

    @property
    def active_grammar(self) -> str:
        return self._active or ""

    @property
    def grammars(self) -> tuple[str, ...]:
        return tuple(self._grammars)

    def accepts(self, words: str, name: str | None = None) -> bool:
        """Whether the grammar (the active one by default) accepts this word sequence."""
        fsg = self._fsgs.get(name or self._active or "")
        return bool(fsg is not None and words and fsg.accept(words))

    # decoding ----------------------------------------------------------------------------------
    def start(self) -> None:
        if self._active is None:
            raise AudioError("no speech grammar is loaded; call set_grammar first.")
        if self._in_utt:
            self._decoder.end_utt()
            if self._phones is not None:
                self._phones.end_utt()
        self._cmn_at_start = self._cmn()
        self._decoder.start_utt()
        if self._phones is not None:
            self._phones.start_utt()
        if self._suppressor is not None:
            self._suppressor.reset()
        self._meter.reset()
        self._utt_audio = bytearray()
        self._utt_overflow = False
        self._in_utt = True
        self._decode_s = 0.0
        self._samples = 0
        self._pending = bytearray() if self._compensator is not None else None

    def feed(self, data: bytes) -> None:
        if not self._in_utt:
            self.start()
        t0 = time.perf_counter()
        self._samples += len(data) // 2
        self._meter.feed(data)
        if self._suppressor is not None:
            data = self._suppressor.process(data)
        if not self._utt_overflow:
            if len(self._utt_audio) + len(data) > int(self.REDECODE_MAX_S * SAMPLE_RATE) * 2:
                self._utt_overflow = True
                self._utt_audio = bytearray()
            else:
                self._utt_audio += data
        if self._pending is None:
            self._process(data)
        else:
            self._pending += data
            if len(self._pending) >= int(NOISE_SECONDS * SAMPLE_RATE) * 2:
                self._settle_noise()
        self._decode_s += time.perf_counter() - t0

    def _process(self, data: bytes) -> None:
        if not data:
            return
        self._decoder.process_raw(data, False, False)
        if self._phones is not None:
            self._phones.process_raw(data, False, False)

    def finish(self) -> Recognition:
        t0 = time.perf_counter()
        if self._in_utt:
            if self._pending is not None:
                self._settle_noise()
            if self._suppressor is not None:
                self._process(self._suppressor.flush())
            self._decoder.end_utt()
            if self._phones is not None:
                self._phones.end_utt()
            self._in_utt = False
        hyp = self._decoder.hyp()
        frames = max(1, self._decoder.n_frames())
        result = self._judge(hyp, frames)
        finalize = time.perf_counter() - t0
        timings = Timings(audio_s=self._samples / SAMPLE_RATE, decode_s=self._decode_s, finalize_s=finalize)
        return _with_timings(result, timings)

    # noise compensation ----------------------------------------------------------------------------
    MAX_DECODERS = 4
    """Decoders kept for the noise levels heard last (each holds the model and every grammar)."""

    def _noise_compensator(self):
        import tempfile

        from teachbot.hardware.audio.noise_compensation import NoiseCompensator
        from teachbot.hardware.audio.speaker_adaptation import AdaptationError

        self._models_dir = tempfile.TemporaryDirectory(prefix="teachbot-noise-models-")
        speech_mean = np.array([float(v) for v in (self.config.cmn_init or CMN_INIT).split(",")])
        try:
            return NoiseCompensator(Path(self._models_dir.name), speech_mean, self.config.hmm)
        except AdaptationError as exc:
            raise AudioUnavailable(f"noise compensation cannot read the acoustic model: {exc}") from None

    def _settle_noise(self) -> None:
        """The utterance's noise is estimated from its start; the decoder for that noise level takes the
        utterance (the held audio first)."""
        from teachbot.hardware.audio.speaker_adaptation import AdaptationError

        held, self._pending = bytes(self._pending or b""), None
        try:
            noise = self._compensator.estimate(np.frombuffer(held, dtype="<i2"))
            if noise is not None and noise.level != self._level:
                self._switch_to(noise)
        except (AudioError, AdaptationError, OSError, ValueError) as exc:  # the decoder in use hears on
            import logging

            logging.getLogger(__name__).warning("noise compensation is off from now on: %s", exc)
            self._compensator = None
        self._process(held)

    def _switch_to(self, noise) -> None:
        decoder = self._decoders.pop(noise.level, None)
        if decoder is None:
            decoder = self._decoder_with(self._compensator.model_for(noise))
        cmn = self._cmn()
        self._decoder.end_utt()  # nothing was decoded in it yet
        self._decoders[noise.level] = decoder
        while len(self._decoders) > self.MAX_DECODERS:
            del self._decoders[next(iter(self._decoders))]
        self._decoder, self._level = decoder, noise.level
        self._set_cmn(cmn)
        if self._active is not None:
            self._decoder.activate_search(self._active)
        self._decoder.start_utt()

    def _decoder_with(self, model: Path):
        """A decoder on the acoustic model in ``model`` with this recognizer's words and grammars."""
        import pocketsphinx

        try:
            decoder = pocketsphinx.Decoder(**{**self._kwargs, "hmm": str(model)})
            for word, (phones, _source) in self.added_words.items():
                decoder.add_word(word, phones, False)
            for name, jsgf in self._grammars.items():
                graph = self._graphs.get(name)
                if graph is None:
                    decoder.add_jsgf_string(name, jsgf)
                    continue
                final, transitions = graph.fsg_transitions()
                decoder.add_fsg(name, decoder.create_fsg(name, start_state=graph.start, final_state=final,
                                                         transitions=transitions))
        except (RuntimeError, ValueError) as exc:
            raise AudioError(f"PocketSphinx could not load the noise-compensated model ({exc}).") from None
        return decoder

    def recognize(self, data: bytes) -> Recognition:
        self.start()
        self.feed(data)
        return self.finish()

    REDECODE_MAX_S = 20.0
    """The longest utterance kept for ``redecode`` (the listener cuts utterances at 15 s): 640 kB at most."""

    def _cmn(self) -> str | None:
        try:
            return self._decoder.get_cmn(False)
        except (RuntimeError, AttributeError, TypeError):  # pragma: no cover - older PocketSphinx
            return None

    def _set_cmn(self, cmn: str | None) -> None:
        if cmn is None:
            return
        try:
            self._decoder.set_cmn(cmn)
        except (RuntimeError, AttributeError, TypeError, ValueError):  # pragma: no cover
            pass

    def redecode(self, name: str, *, min_score_by_snr: tuple[tuple[float, float], ...] | None = None,
                 min_score: float | None = None) -> Recognition | None:
        """The last utterance decoded again through the grammar ``name`` (a second pass, e.g. through what the
        dialogue expects next), judged with its own thresholds (``min_score_by_snr``, else ``min_score``, else
        the configuration's). The cepstral mean is set back to where the utterance began for the pass and to
        where it ended after it, so the pass changes nothing for the next utterance; the active grammar stays.
        ``None`` when there is no utterance to decode again (none finished, one in progress, longer than
        ``REDECODE_MAX_S``). ``timings.finalize_s`` is the pass's time (all of it after the last sample)."""
        if self._in_utt or self._utt_overflow or not self._utt_audio:
            return None
        if name not in self._grammars:
            raise AudioError(f"no speech grammar named '{name}' is loaded.")
        t0 = time.perf_counter()
        active, after = self._active, self._cmn()
        try:
            self._decoder.activate_search(name)
            self._active = name
            self._set_cmn(self._cmn_at_start)
            self._decoder.start_utt()
            self._decoder.process_raw(bytes(self._utt_audio), False, True)
            self._decoder.end_utt()
            hyp = self._decoder.hyp()
            frames = max(1, self._decoder.n_frames())
            result = self._judge(hyp, frames, anchors=min_score_by_snr, min_score=min_score)
        finally:
            self._set_cmn(after)
            if active is not None:
                self._decoder.activate_search(active)
            self._active = active
        seconds = time.perf_counter() - t0
        return _with_timings(result, Timings(audio_s=len(self._utt_audio) / 2 / SAMPLE_RATE, decode_s=0.0,
                                             finalize_s=seconds))

    PRIME_PASSES = 2
    """How often ``prime`` lets the feature extraction hear the audio: one pass moves PocketSphinx's live
    cepstral mean only part of the way from a fresh decoder's default ("turn more down" at 20 dB SNR, en-us@175,
    was heard as "move faster" after one pass and rightly after two)."""

    def prime(self, data: bytes) -> None:
        """Let the feature extraction hear ``data`` without searching, so its running cepstral mean suits
        this audio (a fresh decoder's default mean costs the first utterance dearly)."""
        if self._in_utt:
            raise AudioError("cannot prime the recognizer in the middle of an utterance.")
        if self._suppressor is not None:  # the decoder hears suppressed audio, so its mean is that audio's
            self._suppressor.reset()
            data = self._suppressor.process(data) + self._suppressor.flush()
        for decoder in (self._decoder, self._phones):
            if decoder is None:
                continue
            for _ in range(self.PRIME_PASSES):
                decoder.start_utt()
                decoder.process_raw(data, True, False)
                decoder.end_utt()

    def _word_score(self, hyp, frames: int) -> float:
        """ln(acoustic score) per frame over the segments ``score_span`` names, minus the phone loop's.

        Falls back to the whole path's ln(score) per frame when the segmentation is unavailable.
        """
        own = self._segments_score(self._decoder, words_only=self.config.score_span == "words")
        if own is None:
            return math.log(hyp.score) / frames if hyp.score > 0 else float("-inf")
        if self._phones is not None:
            loop = self._segments_score(self._phones)
            if loop is not None:
                return own - loop
        return own

    @staticmethod
    def _segments_score(decoder, words_only: bool = True) -> float | None:
        total = 0.0
        count = 0
        try:
            for seg in decoder.seg():
                if seg.word == "(NULL)" or (words_only and _is_filler(seg.word)):
                    continue
                n = seg.end_frame - seg.start_frame + 1
                if n <= 0:
                    continue
                total += math.log(seg.ascore) if seg.ascore > 0 else -745.0
                count += n
        except (RuntimeError, TypeError):
            return None
        return total / count if count else None

    def threshold_for(self, snr_db: float | None, anchors: tuple[tuple[float, float], ...] | None = None,
                      min_score: float | None = None) -> float | None:
        """The score threshold for an utterance of this SNR (``min_score_by_snr``, else ``min_score``; the
        arguments, where given, in place of the configuration's)."""
        anchors = self.config.min_score_by_snr if anchors is None else anchors
        floor = self.config.min_score if min_score is None else min_score
        if self.config.min_score is None:  # no threshold at all (a calibration sweep)
            return None
        if not anchors or snr_db is None:
            return floor
        xs, ys = zip(*sorted(anchors))
        import numpy as np

        return float(np.interp(snr_db, xs, ys))

    def _judge(self, hyp, frames: int, anchors: tuple[tuple[float, float], ...] | None = None,
               min_score: float | None = None) -> Recognition:
        grammar = self._active or ""
        snr = self._meter.snr_db()
        if hyp is None or not hyp.hypstr.strip():
            return Recognition(text=None, rejected="no_hypothesis", grammar=grammar, snr_db=snr)
        words = " ".join(re.sub(r"\(\d+\)", "", hyp.hypstr.lower()).split())  # "first(21)": a variant
        score = self._word_score(hyp, frames)
        if GARBAGE_PREFIX in words or not self.accepts(words, grammar):
            return Recognition(text=None, score=score, hypothesis=words, rejected="grammar", grammar=grammar,
                               snr_db=snr)
        spans = self._word_spans()
        share = None if spans is None or not frames else sum(hi - lo for lo, hi in spans) / frames
        outside = self._speech_outside_words(spans)
        low, high = self.threshold_for(snr, anchors, min_score), self.config.min_score_contested
        # The N-best list costs up to ~0.1 s on a long utterance: it is read only where it decides (a score
        # between the two thresholds) or where nothing is decided on the score (calibration, min_score=None).
        contested = False
        if (low is None and self.config.nbest_when_unjudged) or (low is not None and high is not None
                                                                  and low <= score < high):
            contested = self._contested(words)
        threshold = low
        if threshold is not None and contested and high is not None:
            threshold = max(threshold, high)
        weak = threshold is not None and score < threshold
        weak = weak or (self.config.min_word_share is not None and share is not None
                        and share < self.config.min_word_share)
        overheard = (not weak and self.config.max_speech_outside_words is not None and outside is not None
                     and outside > self.config.max_speech_outside_words)
        rejected = "low_score" if weak else "speech_outside_words" if overheard else None
        return Recognition(text=None if rejected else words, score=score, hypothesis=words,
                           rejected=rejected, grammar=grammar, contested=contested,
                           word_share=share, snr_db=snr, threshold=threshold, speech_outside_words=outside)

    def _word_spans(self) -> list[tuple[int, int]] | None:
        """The decoder's frames [start, end) of each of the hypothesis' words (not silences or fillers);
        ``None`` where the segmentation is unavailable."""
        try:
            return [(seg.start_frame, max(seg.start_frame, seg.end_frame + 1)) for seg in self._decoder.seg()
                    if seg.word != "(NULL)" and not _is_filler(seg.word)]
        except (RuntimeError, TypeError):
            return None

    def _speech_outside_words(self, spans: list[tuple[int, int]] | None) -> float | None:
        """Loud frames outside the words' ``spans`` over all frames of the utterance (see
        ``Recognition.speech_outside_words``). The level meter's 10 ms frames and the decoder's start together
        at the utterance's first sample; where the meter holds only the last of a very long utterance's frames,
        the two are aligned at their ends."""
        import numpy as np

        energies = self._meter.energies()  # (n_frames,)
        if spans is None or len(energies) < 20:
            return None
        in_word = np.zeros(len(energies), dtype=bool)
        offset = max(0, self._samples // (SAMPLE_RATE // 100) - len(energies))
        for lo, hi in spans:
            in_word[max(0, lo - offset):max(0, min(hi - offset, len(energies)))] = True
        loud = energies >= self._meter.speech_power() * 10.0 ** (-self.config.loud_within_db / 10.0)
        return float(np.count_nonzero(loud & ~in_word)) / len(energies)

    def _contested(self, words: str) -> bool:
        """Whether the first ``NBEST`` entries of the lattice's N-best list hold another word sequence."""
        try:
            for k, alt in enumerate(self._decoder.nbest()):
                if k >= NBEST:
                    break
                text = " ".join(re.sub(r"\(\d+\)$", "", w) for w in (alt.hypstr or "").lower().split()
                                if not _is_filler(w))  # another pronunciation is not another sentence
                if text and text != words:
                    return True
        except (RuntimeError, TypeError, AttributeError):
            return False
        return False


GARBAGE_PREFIX = "garbagephone"
GARBAGE_PHONES = ("AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH UH UW V W Y Z "
                  "ZH").split()


def _is_filler(word: str) -> bool:
    return word.startswith(("<", "[", "+")) or word.upper() in ("SIL", "</S>", "<S>")


def _with_timings(result: Recognition, timings: Timings) -> Recognition:
    from dataclasses import replace

    return replace(result, timings=timings)
