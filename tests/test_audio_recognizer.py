"""PocketSphinx with JSGF grammars on synthesized speech: text, rejection, the result's fields."""

from __future__ import annotations

import dataclasses

import pytest

from teachbot.hardware.audio import Recognition, Recognizer
from teachbot.hardware.audio.microphone import recognize_file
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
from test_audio_support import SMALL_JSGF, spoken


@pytest.fixture(scope="module")
def small() -> PocketSphinxRecognizer:
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))
    rec.set_grammar(SMALL_JSGF)
    return rec


@pytest.mark.parametrize("text,voice,rate,snr", [
    ("hello robot", "en-us", 160, None),
    ("good afternoon robot", "en-gb", 190, None),
    ("teleoperation system follow me", "en-us", 175, 20.0),
    ("the subtask has three subtasks", "en-us+f3", 165, None),
    ("stop the robot", "en-gb-x-rp", 200, 20.0),
])
def test_in_grammar_sentences_are_recognized(small, text, voice, rate, snr):
    result = small.recognize(spoken(text, voice, rate, snr_db=snr).to_bytes())
    assert result.text == text
    assert result.accepted and result.rejected is None
    assert result.score < 0.0
    assert result.timings.audio_s > 1.0 and result.timings.decode_s > 0.0


def test_out_of_grammar_speech_is_rejected_not_guessed(small):
    for text in ("what is the weather like today", "please call my mother tonight"):
        result = small.recognize(spoken(text).to_bytes())
        assert result.text is None
        assert result.rejected in ("no_hypothesis", "grammar", "low_score")


def test_score_threshold_rejects_and_keeps_the_hypothesis():
    strict = PocketSphinxRecognizer(PocketSphinxConfig(min_score=-1e-6))
    strict.set_grammar(SMALL_JSGF)
    result = strict.recognize(spoken("hello robot").to_bytes())
    assert result.text is None and result.rejected == "low_score" and result.hypothesis == "hello robot"


def test_a_contested_hypothesis_needs_the_stricter_threshold(monkeypatch):
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=-1.0, min_score_contested=-1e-6))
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
    result = small.recognize(spoken("hi robot").to_bytes())
    assert isinstance(result, Recognition) and dataclasses.is_dataclass(result)
    assert isinstance(small, Recognizer)
    assert 0.0 < result.timings.rtf < 10.0


def test_raw_tts_file_with_digital_silence_is_recognized(tmp_path, small):
    from teachbot.hardware.audio.tts import synthesize_to_wav

    path = synthesize_to_wav("good morning robot", tmp_path / "raw.wav")
    assert recognize_file(small, path).text == "good morning robot"
    silent = tmp_path / "silent.wav"
    from teachbot.hardware.audio.signal import Clip, write_wav
    import numpy as np

    write_wav(silent, Clip(np.zeros(16000, dtype=np.int16), 16000))
    result = recognize_file(small, silent)
    assert result.text is None and result.rejected == "no_speech"
