"""PocketSphinx with JSGF grammars on synthesized speech: text, rejection, the result's fields."""

from __future__ import annotations

import dataclasses

import pytest

from teachbot.hardware.audio import Recognition, Recognizer
from teachbot.hardware.audio.microphone import recognize_file
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
from test_audio_support import SMALL_JSGF, recorded_wav, spoken


@pytest.fixture(scope="module")
def small() -> PocketSphinxRecognizer:
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))
    rec.set_grammar(SMALL_JSGF)
    return rec


@pytest.mark.parametrize("text,voice,rate,snr", [
    ("hello robot", "en-us", 170, None),
    ("good afternoon robot", "en-gb", 185, None),
    ("teleoperation system follow me", "en-us+f3", 170, 20.0),
    ("the subtask has three subtasks", "en-us+f3", 165, None),
    ("stop the robot", "en-gb-x-rp", 200, 20.0),
])
def test_in_grammar_sentences_are_recognized(small, text, voice, rate, snr):
    result = small.recognize(spoken(text, voice, rate, snr_db=snr).to_bytes())
    assert result.text == text
    assert result.accepted and result.rejected is None
    assert result.score < 0.0
    assert result.timings.audio_s > 1.0 and result.timings.decode_s > 0.0


def test_out_of_grammar_speech_is_rejected_not_guessed():
    calibrated = PocketSphinxRecognizer()  # the default rejection threshold, as teachbot listens
    calibrated.set_grammar(SMALL_JSGF)
    for text in ("what is the weather like today", "please call my mother tonight"):
        result = calibrated.recognize(spoken(text).to_bytes())
        assert result.text is None
        assert result.rejected in ("no_hypothesis", "grammar", "low_score", "speech_outside_words")


def test_score_threshold_rejects_and_keeps_the_hypothesis():
    strict = PocketSphinxRecognizer(PocketSphinxConfig(min_score=-1e-6, min_score_by_snr=()))
    strict.set_grammar(SMALL_JSGF)
    result = strict.recognize(spoken("hello robot").to_bytes())
    assert result.text is None and result.rejected == "low_score" and result.hypothesis == "hello robot"


def test_a_contested_hypothesis_needs_the_stricter_threshold(monkeypatch):
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=-1.0, min_score_contested=-1e-6,
                                                    min_score_by_snr=()))
    rec.set_grammar(SMALL_JSGF)
    audio = spoken("hello robot").to_bytes()
    calls = []
    real = rec._contested
    monkeypatch.setattr(rec, "_contested", lambda words: calls.append(real(words)) or False)
    kept = rec.recognize(audio)
    assert kept.text == "hello robot" and not kept.contested
    assert calls and isinstance(calls[0], bool)  # the N-best list was really consulted
    monkeypatch.setattr(rec, "_contested", lambda words: True)
    doubted = rec.recognize(audio)
    assert doubted.text is None and doubted.rejected == "low_score" and doubted.contested
    assert doubted.hypothesis == "hello robot" and doubted.score > -1.0  # min_score alone would have kept it
    loose = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, min_score_contested=-1e-6))
    loose.set_grammar(SMALL_JSGF)
    monkeypatch.setattr(loose, "_contested", lambda words: True)
    assert loose.recognize(audio).text == "hello robot"  # no threshold at all: nothing is rejected on score


def test_grammar_acceptance_and_switching(small):
    assert small.accepts("stop the robot") and not small.accepts("stop the")
    small.set_grammar("#JSGF V1.0;\ngrammar s;\npublic <u> = stop | emergency stop;\n", "stop_only")
    assert small.active_grammar == "main"  # adding a grammar does not switch to it
    small.use("stop_only")
    try:
        assert small.recognize(spoken("hello robot").to_bytes()).text != "hello robot"
        assert small.recognize(spoken("emergency stop").to_bytes()).text == "emergency stop"
    finally:
        small.use("main")


def test_recognition_is_a_typed_value(small):
    result = small.recognize(spoken("hello robot").to_bytes())
    assert isinstance(result, Recognition) and dataclasses.is_dataclass(result)
    assert isinstance(small, Recognizer)
    assert 0.0 < result.timings.rtf < 10.0


def test_raw_tts_file_with_digital_silence_is_recognized(tmp_path, small):
    path = recorded_wav(tmp_path / "raw.wav", "hello robot")  # the synthesizer's own output
    assert recognize_file(small, path).text == "hello robot"
    silent = tmp_path / "silent.wav"
    from teachbot.hardware.audio.signal import Clip, write_wav
    import numpy as np

    write_wav(silent, Clip(np.zeros(16000, dtype=np.int16), 16000))
    result = recognize_file(small, silent)
    assert result.text is None and result.rejected == "no_speech"


class _Seg:
    def __init__(self, word, start, end, ln_per_frame):
        import math

        self.word, self.start_frame, self.end_frame = word, start, end
        self.ascore = math.exp(ln_per_frame * (end - start + 1))


class _Decoder:
    def __init__(self, segs):
        self._segs = segs

    def seg(self):
        return iter(self._segs)


def test_the_utterance_score_counts_the_pauses_the_words_leave():
    """Speech a short sentence cannot explain goes to pauses between and after its words: the words' own score
    does not see it, the utterance score does."""
    clean = [_Seg("(NULL)", -1, -1, 0.0), _Seg("<sil>", 0, 9, -0.001), _Seg("hello", 10, 29, -0.002),
             _Seg("robot", 30, 49, -0.002), _Seg("<sil>", 50, 59, -0.001)]
    stuffed = clean[:3] + [_Seg("<sil>", 30, 69, -0.008), _Seg("robot", 70, 89, -0.002),
                           _Seg("[NOISE]", 90, 119, -0.008)]
    words = PocketSphinxRecognizer._segments_score
    assert words(_Decoder(clean)) == pytest.approx(-0.002) == words(_Decoder(stuffed))  # words alike
    whole_clean = words(_Decoder(clean), words_only=False)
    whole_stuffed = words(_Decoder(stuffed), words_only=False)
    assert whole_clean == pytest.approx((-0.001 * 20 - 0.002 * 40) / 60)
    assert whole_stuffed == pytest.approx((-0.001 * 10 - 0.002 * 40 - 0.008 * 70) / 120)
    assert whole_stuffed < -0.004 < whole_clean  # a threshold between them tells the two apart


def test_the_score_span_is_chosen_by_the_config():
    audio = spoken("hello robot", snr_db=20.0).to_bytes()
    scores = {}
    for span in ("words", "utterance"):
        rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, score_span=span))
        rec.set_grammar(SMALL_JSGF)
        result = rec.recognize(audio)
        assert result.text == "hello robot"
        scores[span] = result.score
    assert scores["words"] != scores["utterance"]  # the lead-in and tail silence count in one only


def test_noisy_counts_keep_their_path_through_the_stage_grammar():
    """At PocketSphinx's default word-exit beam (7e-29) this clip came out as "the fifth subtask is tilt up
    juice" through the introduction grammar (and in the bench other noisy counts as no hypothesis at all)."""
    from teachbot.grammar import load_grammar
    from teachbot.speech.evaluation import default_names
    from teachbot.speech.understanding import SpeechInput

    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))
    SpeechInput(load_grammar(), rec, names=default_names()).set_stage("introduction")
    clip = spoken("it has two subtasks", "en-us", 150, snr_db=20.0, seed=0)
    heard = recognize_file(rec, clip, grammar="stage_introduction").text
    # the stage grammar now has every typed wording ("it have two subtasks" too): the intent is what counts
    intent = load_grammar().parse(heard or "")
    assert intent.family == "steps" and intent.count == 2


def _swelling_noise(seconds: float, dbfs: float, seed: int):
    import numpy as np

    from teachbot.hardware.audio.signal import Clip

    n = int(seconds * 16000)
    rng = np.random.default_rng(seed)
    spectrum = np.fft.rfft(rng.normal(0, 1, n))
    spectrum /= np.maximum(np.fft.rfftfreq(n, 1 / 16000), 30.0) / 30.0  # brown-like, as room rumble
    x = np.fft.irfft(spectrum, n)
    x = x / np.sqrt(np.mean(x * x)) * 32768 * 10 ** (dbfs / 20) * (1 + 0.6 * np.sin(2 * np.pi * np.arange(n) / 80000))
    return Clip(np.clip(x, -32768, 32767).astype(np.int16), 16000)


def test_noise_taken_for_speech_is_not_a_short_word():
    """Loud swelling noise makes the endpointer fire; the grammar then fits one short word ("bye", "no") into
    seconds of filler, scoring better per frame than speech. The words' share of the utterance tells them apart."""
    from teachbot.grammar import load_grammar
    from teachbot.hardware.audio.microphone import Listener, WavFileSource
    from teachbot.speech.understanding import SpeechInput
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()
    results = {}
    for share in (None, 0.2):  # the overheard-speech rule off: this is the word-share rule's test
        rec = PocketSphinxRecognizer(PocketSphinxConfig(min_word_share=share, max_speech_outside_words=None))
        speech = SpeechInput(grammar, rec)
        speech.set_stage("practice")
        heard = [h.recognition for h in Listener(rec, main_grammar=speech.main_grammar).utterances(
            WavFileSource(_swelling_noise(40.0, -30.0, seed=8)))]
        results[share] = heard
    without = [r for r in results[None] if r.accepted]
    kept = [r for r in results[0.2] if r.accepted]
    assert len(without) >= 4 and len(kept) < len(without) / 2  # noise gave intents; most of them go
    short = [r for r in results[0.2] if r.word_share is not None and r.word_share < 0.2]
    assert short and not any(r.accepted for r in short)  # a word in seconds of filler is never taken
    # what is left of noise as an intent (a whole-utterance phantom) is the benchmark's to count (bench asr)
    rec = PocketSphinxRecognizer()
    rec.set_grammar(SMALL_JSGF)
    said = rec.recognize(spoken("stop the robot", "en-gb-x-rp", 200).to_bytes())
    assert said.text == "stop the robot" and said.word_share > 0.2
