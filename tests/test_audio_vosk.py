"""The Vosk engine up to the model call (no English model can be downloaded here)."""

from __future__ import annotations

import json

import pytest

from teachbot.hardware.audio import AudioUnavailable, make_recognizer
from teachbot.hardware.audio.vosk_engine import ENV_VAR, VoskConfig, VoskRecognizer, check_model_dir, \
    vosk_model_path
from test_audio_support import SMALL_JSGF


def test_model_path_from_option_or_environment(tmp_path):
    assert vosk_model_path(None, {}) is None
    assert vosk_model_path(None, {ENV_VAR: str(tmp_path)}) == tmp_path
    assert vosk_model_path(str(tmp_path / "x"), {ENV_VAR: str(tmp_path)}) == tmp_path / "x"


def test_missing_or_incomplete_model_is_one_sentence(tmp_path):
    with pytest.raises(AudioUnavailable, match="no Vosk model at"):
        make_recognizer(environ={ENV_VAR: str(tmp_path / "nowhere")})
    (tmp_path / "file").write_text("x")
    with pytest.raises(AudioUnavailable, match="is a file"):
        check_model_dir(tmp_path / "file")
    model = tmp_path / "model"
    (model / "am").mkdir(parents=True)
    with pytest.raises(AudioUnavailable, match="final.mdl"):
        check_model_dir(model)
    (model / "am" / "final.mdl").write_bytes(b"")
    with pytest.raises(AudioUnavailable, match="HCLr.fst"):
        check_model_dir(model)
    (model / "graph").mkdir()
    (model / "graph" / "HCLr.fst").write_bytes(b"")
    (model / "graph" / "Gr.fst").write_bytes(b"")
    check_model_dir(model)  # complete enough to hand to vosk
    with pytest.raises(AudioUnavailable, match="could not load the model") as info:
        make_recognizer(vosk_model=str(model))  # the real vosk refuses the empty files
    assert "\n" not in str(info.value)


def test_without_model_pocketsphinx_is_used():
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer

    assert isinstance(make_recognizer(environ={}), PocketSphinxRecognizer)


class FakeKaldi:
    """Stands in for vosk.KaldiRecognizer: returns a scripted result and records the phrase list."""

    script: dict = {}
    seen: list = []

    def __init__(self, model, rate, grammar):
        self.grammar = json.loads(grammar)
        FakeKaldi.seen.append((rate, self.grammar))
        self.audio = 0

    def SetWords(self, flag):
        pass

    def AcceptWaveform(self, data):
        self.audio += len(data)
        return False

    def FinalResult(self):
        return json.dumps(FakeKaldi.script)


@pytest.fixture()
def vosk():
    rec = VoskRecognizer(VoskConfig(model_path="unused", min_confidence=0.6), model_factory=lambda p: object(),
                         recognizer_factory=FakeKaldi)
    rec.set_grammar(SMALL_JSGF)
    return rec


def say(words, conf=0.9):
    FakeKaldi.script = {"text": words, "result": [{"word": w, "conf": conf} for w in words.split()]}


def test_phrase_list_is_the_grammar_sentences(vosk):
    phrases = vosk.phrase_list()
    assert "hello robot" in phrases and "teleoperation system follow me" in phrases and phrases[-1] == "[unk]"
    say("hello robot")
    vosk.recognize(b"\0" * 3200)
    rate, grammar = FakeKaldi.seen[-1]
    assert rate == 16000.0 and grammar == phrases


def test_results_are_checked_against_the_grammar(vosk):
    say("hello robot")
    assert vosk.recognize(b"\0" * 3200).text == "hello robot"
    say("robot hello")
    r = vosk.recognize(b"\0" * 3200)
    assert r.text is None and r.rejected == "grammar"
    say("hello [unk]")
    assert vosk.recognize(b"\0" * 3200).rejected == "grammar"
    say("hello robot", conf=0.3)
    r = vosk.recognize(b"\0" * 3200)
    assert r.rejected == "low_score" and r.hypothesis == "hello robot"
    FakeKaldi.script = {"text": ""}
    assert vosk.recognize(b"\0" * 3200).rejected == "no_hypothesis"
