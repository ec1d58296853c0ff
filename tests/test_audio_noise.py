"""Noise in front of the recognizer: the level meter behind the SNR-dependent threshold, the noise suppressor,
and the extra evidence a spoken "yes" or "no" needs."""

from __future__ import annotations

import numpy as np
import pytest

from teachbot.hardware.audio.base import Recognition
from teachbot.hardware.audio.denoise import DenoiseConfig, NoiseSuppressor
from teachbot.hardware.audio.signal import LevelMeter


def _noise(seconds: float, dbfs: float, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 32768.0 * 10 ** (dbfs / 20), int(seconds * 16000))


def _tone(seconds: float, dbfs: float, hz: float = 440.0) -> np.ndarray:
    t = np.arange(int(seconds * 16000)) / 16000
    return np.sqrt(2) * 32768.0 * 10 ** (dbfs / 20) * np.sin(2 * np.pi * hz * t)


def _bytes(x: np.ndarray) -> bytes:
    return np.clip(np.round(x), -32768, 32767).astype("<i2").tobytes()


def _run(suppressor: NoiseSuppressor, x: np.ndarray, block: int = 480) -> np.ndarray:
    data = _bytes(x)
    out = b"".join(suppressor.process(data[i:i + 2 * block]) for i in range(0, len(data), 2 * block))
    return np.frombuffer(out + suppressor.flush(), dtype="<i2").astype(np.float64)


def _dbfs(x: np.ndarray) -> float:
    return 20 * np.log10(np.sqrt(np.mean(x ** 2)) / 32768.0)


@pytest.mark.parametrize("split", [(0.6, 1.0), (0.5, 2.0)])
def test_level_meter_reads_speech_over_background(split):
    """A tone at -10 dBFS after and before stretches of -50 dBFS noise: 40 dB apart, as constructed."""
    pause, loud = split
    x = np.concatenate([_noise(pause, -50.0), _tone(loud, -10.0) + _noise(loud, -50.0, seed=1), _noise(0.3, -50.0, 2)])
    meter = LevelMeter()
    data = _bytes(x)
    for i in range(0, len(data), 962):  # blocks that do not end on a frame
        meter.feed(data[i:i + 962])
    assert meter.snr_db() == pytest.approx(40.0, abs=1.5)
    meter.reset()
    assert meter.snr_db() is None  # nothing heard yet


def test_suppressor_with_unit_gain_gives_back_its_input():
    x = _tone(1.0, -20.0) + _noise(1.0, -30.0)
    out = _run(NoiseSuppressor(DenoiseConfig(gain_floor=1.0, min_level_dbfs=-100.0)), x)
    ref = np.round(np.clip(x, -32768, 32767))
    assert len(out) == len(x)
    assert np.array_equal(out[512:], ref[512:])  # the first half frame has one window only


def test_suppressor_lowers_steady_noise_and_keeps_a_loud_tone():
    noise = _noise(2.0, -30.0, seed=4)
    x = noise.copy()
    x[8000:24000] += _tone(1.0, -10.0)
    suppressor = NoiseSuppressor()
    out = _run(suppressor, x)
    assert suppressor.noise_dbfs == pytest.approx(-30.0, abs=1.0)
    assert _dbfs(out[26000:]) < _dbfs(x[26000:]) - 10.0  # noise alone, after the tone
    assert _dbfs(out[10000:22000]) == pytest.approx(_dbfs(x[10000:22000]), abs=1.0)


def test_suppressor_leaves_a_quiet_floor_alone():
    x = _noise(1.0, -50.0) + np.concatenate([np.zeros(6400), _tone(0.6, -15.0)])  # the tone after 0.4 s
    suppressor = NoiseSuppressor()
    out = _run(suppressor, x)
    assert np.array_equal(out, np.round(x))


def test_threshold_follows_the_snr_between_anchors():
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer

    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=-0.003, min_score_by_snr=((30.0, -0.003),
                                                                                      (10.0, -0.002)),
                                                    accent_voices=(), variants={}))
    assert rec.threshold_for(20.0) == pytest.approx(-0.0025)
    assert rec.threshold_for(45.0) == pytest.approx(-0.003) and rec.threshold_for(0.0) == pytest.approx(-0.002)
    assert rec.threshold_for(None) == pytest.approx(-0.003)  # unknown SNR: the plain threshold


def test_a_weak_yes_is_refused_but_the_same_score_passes_for_another_sentence():
    from teachbot.grammar import load_grammar
    from teachbot.speech.understanding import ConfirmationEvidence, SpeechInput

    class Words:  # the understanding layer only; recognition results are given
        sample_rate = 16000

        def set_grammar(self, jsgf, name="main"):
            pass

    speech = SpeechInput(load_grammar(), Words(), confirmation=ConfirmationEvidence(min_margin=0.0005,
                                                                                  min_word_share=0.4))
    weak_yes = Recognition(text="yes", score=-0.0025, hypothesis="yes", word_share=0.6, threshold=-0.0028)
    assert speech.understand(weak_yes).intent is None
    assert speech.understand(weak_yes).recognition.rejected == "weak_confirmation"
    short_no = Recognition(text="no", score=-0.001, hypothesis="no", word_share=0.2, threshold=-0.0028)
    assert speech.understand(short_no).intent is None
    strong_yes = Recognition(text="yes", score=-0.0015, hypothesis="yes", word_share=0.6, threshold=-0.0028)
    assert speech.understand(strong_yes).intent.family == "yes"
    other = Recognition(text="move more left", score=-0.0025, hypothesis="move more left", word_share=0.6,
                        threshold=-0.0028)
    assert speech.understand(other).intent.family == "feedback"


def test_snr_anchors_take_each_noise_conditions_own_threshold():
    """Quiet clips: in-grammar -0.0030, out-of-grammar -0.0045; noisy clips score higher, -0.0015 and -0.0022.
    One threshold per condition separates both; anchors sit at each condition's median SNR."""
    from teachbot.bench.asr_calibration import choose_by_snr, confirmation_margins
    from teachbot.speech.evaluation import Trial

    def trial(sentence, in_grammar, noise, score, snr, hyp=None):
        text = hyp or sentence
        rec = Recognition(text=text, score=score, hypothesis=text, snr_db=snr)
        return Trial(sentence, "stage_practice", in_grammar, f"v@150/{noise}", rec, 1.0, 1.0, 0.4)

    trials = []
    for k in range(20):
        trials.append(trial("move more left", True, "floor", -0.0030, 33.0 + 0.1 * k))
        trials.append(trial("how old are you", False, "floor", -0.0045, 33.0, hyp="move more right"))
        trials.append(trial("move more left", True, "snr10", -0.0015, 13.0 + 0.1 * k))
        trials.append(trial("how old are you", False, "snr10", -0.0022, 13.0, hyp="no undo"))
    intent_of = {"move more left": "feedback left", "move more right": "feedback right", "no undo": "no"}.get
    anchors = choose_by_snr(trials, lambda s: intent_of(s) or "none")
    assert anchors == ((13.0, -0.0015), (33.0, -0.003))
    margins = confirmation_margins(trials, lambda s: intent_of(s) or "none", lambda snr: -0.0015)
    assert margins["true"] == [] and margins["false"] == [pytest.approx(-0.0007)] * 20
