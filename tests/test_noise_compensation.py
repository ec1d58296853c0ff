"""The acoustic model compensated for a room's noise (PMC): the means move where the noise puts them, the
written model loads in PocketSphinx, and a recognizer that compensates keeps its words and grammars when it
changes models. Speech: committed clips (tests/data/speech), mixed with noise here."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from teachbot.hardware.audio.noise_compensation import (LEVEL_STEP, NoiseCompensator, NoiseEstimate,
                                                        cepstral_basis, compensated_means, write_means)
from teachbot.hardware.audio.pocketsphinx_engine import CMN_INIT, PocketSphinxConfig, PocketSphinxRecognizer
from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, add_noise_floor, add_noise_snr, pad, read_wav, resample
from teachbot.hardware.audio.speaker_adaptation import AcousticModel, _gaussians

SPEECH = Path(__file__).resolve().parent / "data" / "speech"
SPEECH_MEAN = np.array([float(v) for v in CMN_INIT.split(",")])


@pytest.fixture(scope="module")
def model():
    return AcousticModel.load()


def _noisy(name: str, snr_db: float, seed: int = 1) -> bytes:
    clip = pad(resample(read_wav(SPEECH / name)), 0.6, 0.5)
    if snr_db is not None:
        clip = add_noise_snr(clip, snr_db, seed=seed)
    return add_noise_floor(clip, MIC_FLOOR_DBFS, seed=seed + 1).samples.astype("<i2").tobytes()


def test_the_basis_is_pocketsphinx_dct_and_its_lifter(model):
    to_log, to_cep = cepstral_basis(model.feat_params)
    assert to_log.shape == (25, 13) and to_cep.shape == (13, 25)
    assert np.allclose(to_cep @ to_log, np.eye(13))  # the kept cepstra survive the way there and back
    flat = to_cep @ np.full(25, 2.0)  # a flat log spectrum has only c0: sqrt(25) * 2 = 10
    assert flat[0] == pytest.approx(10.0) and np.allclose(flat[1:], 0.0, atol=1e-9)
    lifter = [1.0] + [1 + 11 * np.sin(np.pi * k / 22) for k in range(1, 13)]  # sphinx_fe's -lifter 22
    assert np.allclose(np.linalg.norm(to_cep, axis=1), lifter)  # each DCT row has length one before it


def test_noise_far_below_the_speech_leaves_the_model_as_it_was(model):
    quiet = SPEECH_MEAN.copy()
    quiet[0] -= 200.0  # e^-40 of the speech's power in every filter
    out = compensated_means(model.means, quiet, SPEECH_MEAN, model.feat_params)
    assert np.allclose(out, model.means, atol=1e-6)


def test_loud_noise_pulls_every_mean_toward_it_and_leaves_the_deltas(model):
    to_log, to_cep = cepstral_basis(model.feat_params)
    loud = SPEECH_MEAN.copy()
    loud[0] += 15.0
    out = compensated_means(model.means, loud, SPEECH_MEAN, model.feat_params)
    assert np.array_equal(out[:, 1:], model.means[:, 1:])
    # spread of the static means (how different the sounds are) shrinks: noise masks the differences
    before = np.std((model.means[:, 0] @ to_log.T).reshape(-1, 25), axis=0)
    after = np.std((out[:, 0] @ to_log.T).reshape(-1, 25), axis=0)
    assert np.all(after < before)


def test_a_written_model_reads_back_and_pocketsphinx_loads_it(model, tmp_path):
    import pocketsphinx

    means = model.means.copy()
    means[:, 0, :, 0] += 0.5
    folder = write_means(model, means, tmp_path / "m")
    assert np.allclose(_gaussians(folder / "means"), means.astype(np.float32))
    assert (folder / "mdef").resolve() == (model.path / "mdef").resolve()
    pocketsphinx.Decoder(hmm=str(folder), lm=None, loglevel="FATAL")  # a bad checksum is fatal here


def test_the_noise_is_taken_from_the_quiet_frames_and_levels_group_it(model, tmp_path):
    compensator = NoiseCompensator(tmp_path, SPEECH_MEAN)
    samples = np.frombuffer(_noisy("hello_robot__en_us_170.flac", 10.0), dtype="<i2")
    noise = compensator.estimate(samples[:8000])
    louder = compensator.estimate(np.frombuffer(_noisy("hello_robot__en_us_170.flac", 0.0), dtype="<i2")[:8000])
    assert louder.cepstrum[0] > noise.cepstrum[0] + 5  # 10 dB more noise: c0 up by about 11.5
    assert compensator.estimate(samples[:800]) is None  # 50 ms: too little to say
    same = noise.cepstrum.copy()
    same[0] = (noise.level + 0.5) * LEVEL_STEP  # another estimate in the same level
    assert compensator.model_for(noise) == compensator.model_for(NoiseEstimate(same))  # one model, written once
    assert len(list(tmp_path.iterdir())) == 1


def test_a_compensating_recognizer_hears_noisy_speech_better_and_keeps_its_words():
    plain = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, min_score_by_snr=()))
    compensating = PocketSphinxRecognizer(replace(plain.config, noise_compensation=True))
    jsgf = "#JSGF V1.0;\ngrammar g;\npublic <u> = hello (robot | zorblax) | grasp the (knife | zorblax) | stop;\n"
    scores = []
    for rec in (plain, compensating):
        rec.set_grammar(jsgf, "new_words")
        got = rec.recognize(_noisy("grasp_the_zorblax__en_us_170.flac", 20.0))
        scores.append(got.score)
        assert got.text == "grasp the zorblax"  # a word added before the model changed is still there
    assert compensating._level is not None  # the utterance was decoded on a compensated model
    assert scores[1] > scores[0]  # which fits the noisy speech better
    # a second grammar loaded after the change reaches the decoder in use, and a short utterance decodes
    compensating.set_grammar("#JSGF V1.0;\ngrammar h;\npublic <u> = hello robot | emergency stop;\n", "other")
    compensating.use("other")
    assert compensating.recognize(_noisy("emergency_stop__en_us_170.flac", 20.0)).text == "emergency stop"
    short = compensating.recognize(_noisy("emergency_stop__en_us_170.flac", None)[:3200])  # 0.1 s: no estimate
    assert short.text is None  # the quiet before the words: nothing said, and nothing broke


def test_with_a_voice_profile_the_model_is_not_compensated(tmp_path):
    from teachbot.hardware.audio.speaker_adaptation import MllrTransform

    profile = MllrTransform(np.eye(13)[None].repeat(3, axis=0), np.zeros((3, 13)), frames=2000).write(tmp_path / "v")
    rec = PocketSphinxRecognizer(replace(PocketSphinxConfig.calibrated(str(profile)), noise_compensation=True))
    rec.set_grammar("#JSGF V1.0;\ngrammar h;\npublic <u> = hello robot | emergency stop;\n", "g")
    assert rec.recognize(_noisy("hello_robot__en_us_170.flac", 10.0)).hypothesis == "hello robot"
    assert rec._level is None


def test_a_model_that_cannot_be_written_leaves_the_recognizer_hearing_uncompensated(caplog):
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, min_score_by_snr=(), noise_compensation=True))
    rec.set_grammar("#JSGF V1.0;\ngrammar h;\npublic <u> = hello robot | emergency stop;\n", "g")

    def full_disk(noise):
        raise OSError(28, "No space left on device")

    rec._compensator.model_for = full_disk
    assert rec.recognize(_noisy("hello_robot__en_us_170.flac", 20.0)).text == "hello robot"
    assert rec._compensator is None and rec._level is None
    assert "noise compensation is off" in caplog.text
    assert rec.recognize(_noisy("emergency_stop__en_us_170.flac", 20.0)).text == "emergency stop"
