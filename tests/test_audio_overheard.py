"""Speech outside a hypothesis' words: one speaker's sentence leaves only pauses and background there; other
people talking around it leave speech the grammar's path had to call filler, and the recognizer refuses it."""

from __future__ import annotations

import numpy as np
import pytest

from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MAX_SPEECH_OUTSIDE_WORDS, PocketSphinxConfig, \
    PocketSphinxRecognizer
from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, Clip, add_noise_floor, pad

from test_audio_support import SMALL_JSGF, recorded, spoken


def _recognizer(max_outside: float | None) -> PocketSphinxRecognizer:
    # no score threshold and no word-share rule: whatever is refused here is refused by the overheard-speech rule
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, min_score_by_snr=(), min_word_share=None,
                                                    max_speech_outside_words=max_outside))
    rec.set_grammar(SMALL_JSGF)
    return rec


def _talked_over(text: str, voice: str, rate: int) -> Clip:
    """``text`` with two other talkers' out-of-grammar sentences at 0.6 of its level: one ending as it starts,
    the other starting before it ends."""
    command = recorded(text, voice, rate).samples.astype(np.float64)
    before = 0.6 * recorded("what is the weather like today", "en-us", 170).samples.astype(np.float64)
    after = 0.6 * recorded("please call my mother tonight", "en-us", 170).samples.astype(np.float64)
    start = len(before) - 4000  # the first talker's last quarter second under the command's start
    mix = np.zeros(start + len(command) + len(after))
    mix[:len(before)] += before
    mix[start:start + len(command)] += command
    later = start + len(command) - 4000
    mix[later:later + len(after)] += after
    clip = Clip(np.clip(np.round(mix), -32768, 32767).astype(np.int16), 16000)
    return add_noise_floor(pad(clip, 0.5, 0.8), MIC_FLOOR_DBFS, seed=3)


@pytest.fixture(scope="module")
def overheard() -> PocketSphinxRecognizer:
    return _recognizer(DEFAULT_MAX_SPEECH_OUTSIDE_WORDS)


@pytest.mark.parametrize("text,voice,rate,snr", [
    ("hello robot", "en-us", 170, None),
    ("stop the robot", "en-gb-x-rp", 200, None),
    ("teleoperation system follow me", "en-us+f3", 170, 10.0),
    ("the subtask has three subtasks", "en-us+f3", 165, 10.0),
])
def test_one_speaker_leaves_no_speech_outside_the_words(overheard, text, voice, rate, snr):
    result = overheard.recognize(spoken(text, voice, rate, snr_db=snr).to_bytes())
    assert result.text == text and result.rejected is None
    assert result.speech_outside_words is not None and result.speech_outside_words < DEFAULT_MAX_SPEECH_OUTSIDE_WORDS


@pytest.mark.parametrize("text,voice,rate", [
    ("hello robot", "en-us", 170),
    ("stop following me", "en-us", 190),
    ("the subtask has three subtasks", "en-us+f3", 165),
])
def test_a_sentence_with_others_talking_around_it_is_refused(overheard, text, voice, rate):
    audio = _talked_over(text, voice, rate).to_bytes()
    result = overheard.recognize(audio)
    assert result.text is None and result.rejected == "speech_outside_words"
    assert result.hypothesis is not None
    assert result.speech_outside_words > DEFAULT_MAX_SPEECH_OUTSIDE_WORDS
    # the same decode with the rule off takes the hypothesis: the rule is what refused it
    assert _recognizer(None).recognize(audio).text == result.hypothesis


def test_the_rule_is_off_without_a_threshold():
    result = _recognizer(None).recognize(spoken("hello robot").to_bytes())
    assert result.text == "hello robot" and result.speech_outside_words is not None


def test_the_threshold_lies_between_one_speaker_and_babble():
    from teachbot.bench.asr_overheard import choose

    # the geometric mean of the largest one-speaker share and the smallest babble share
    assert choose([0.0, 0.002, 0.004], [0.25, 0.009, 0.3]) == pytest.approx(0.006)
    # one speaker leaving nothing outside: the right end counts as 0.001
    assert choose([0.0, 0.0], [0.04]) == pytest.approx(0.002 * 3.1622776601683795)
    # babble that leaves no more than the speaker does cannot be refused: it does not move the threshold
    assert choose([0.0, 0.004], [0.0, 0.003, 0.009, 0.3]) == pytest.approx(0.006)
    assert choose([0.0, 0.05], [0.04, 0.05]) is None  # no babble above the speaker: nothing to choose
    assert choose([], [0.04]) is None and choose([0.001], []) is None


def test_calibration_babble_is_not_the_held_out_babble():
    from teachbot.bench.asr import BABBLE_TALKERS, CALIBRATION_BABBLE_TALKERS, HELD_OUT_VOICES
    from teachbot.speech.evaluation import CALIBRATION_VOICES

    calibration_voices = {("espeak-ng", v.voice, v.rate_wpm) for v in CALIBRATION_VOICES}
    assert calibration_voices <= set(CALIBRATION_BABBLE_TALKERS)
    # no held-out voice and no held-out babble talker speaks in the calibration babble
    held = {(engine, voice) for engine, voice, _ in BABBLE_TALKERS} | set(HELD_OUT_VOICES)
    assert not held & {(engine, voice) for engine, voice, _ in CALIBRATION_BABBLE_TALKERS}
