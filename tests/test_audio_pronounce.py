"""Pronunciations for words the bundled dictionary lacks; a missing word never reaches the decoder."""

from __future__ import annotations

import pytest

from teachbot.hardware.audio.base import AudioError
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer, jsgf_words
from teachbot.hardware.audio.pronounce import ARPABET, Pronouncer, ipa_to_arpabet, spell_out
from test_audio_support import spoken


@pytest.fixture(scope="module")
def recognizer() -> PocketSphinxRecognizer:
    return PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))


def test_teachbot_words_are_missing_from_the_dictionary_and_get_added(recognizer):
    for word in ("teleoperation", "subtask", "subtasks"):
        assert recognizer.lookup(word) is None or word in recognizer.added_words
    recognizer.add_words(["teleoperation", "subtask", "subtasks", "robot"])
    assert recognizer.lookup("subtasks") == "S AH B T AE S K S"
    assert recognizer.added_words["teleoperation"][1] == "teachbot"
    assert "robot" not in recognizer.added_words  # already in the dictionary


def test_sources_in_order(recognizer):
    p = Pronouncer(lookup=recognizer.lookup)
    assert p.pronounce("robot")[1] == "dictionary"
    phones, source = p.pronounce("knifeblock")
    assert source == "compound" and phones == f"{recognizer.lookup('knife')} {recognizer.lookup('block')}"
    phones, source = p.pronounce("zorblax")
    import shutil

    # espeak-ng's phonemes when it is installed, else the spelling rules: a pronunciation either way
    assert source == ("espeak" if shutil.which("espeak-ng") or shutil.which("espeak") else "spelling")
    assert all(ph in ARPABET for ph in phones.split()) and phones.startswith("Z")
    offline = Pronouncer(lookup=lambda w: None, use_espeak=False)
    phones, source = offline.pronounce("zorblax")
    assert source == "spelling" and phones.split()[0] == "Z"


def test_ipa_and_spelling_give_arpabet():
    assert ipa_to_arpabet("həlˈoʊ") == "HH AH L OW"
    assert ipa_to_arpabet("tʃˈɜːtʃ") == "CH ER CH"
    assert spell_out("shelf") == "SH EH L F"
    assert all(ph in ARPABET for ph in spell_out("qwertyuiop").split())


def test_grammar_with_unknown_words_loads_and_recognizes_them(recognizer):
    jsgf = "#JSGF V1.0;\ngrammar g;\npublic <u> = hello (robot | zorblax) | grasp the (knife | zorblax) | stop;\n"
    assert "zorblax" in jsgf_words(jsgf)
    recognizer.set_grammar(jsgf, "new_words")
    recognizer.use("new_words")
    assert "zorblax" in recognizer.added_words
    result = recognizer.recognize(spoken("grasp the zorblax").to_bytes())
    assert result.text == "grasp the zorblax"
    result = recognizer.recognize(spoken("hello robot", "en-gb").to_bytes())
    assert result.text == "hello robot"


def test_unusable_words_and_phones_are_clear_errors(recognizer):
    with pytest.raises(AudioError, match="cannot be a word"):
        recognizer.add_words(["two words"])
    with pytest.raises(AudioError, match="ARPABET"):
        recognizer.add_word("blorp", "Q Q Q")
    with pytest.raises(AudioError, match="JSGF"):
        recognizer.set_grammar("#JSGF V1.0;\ngrammar g;\npublic <u> = hello ( robot ;\n", "broken")


def test_variants_sit_beside_the_dictionary_and_report_the_word():
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
    from teachbot.hardware.audio.pronounce import VARIANTS

    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))
    assert rec.added_words["first(21)"] == (VARIANTS["first"][0], "variant")
    assert rec.lookup("first") == "F ER S T"  # the dictionary's own comes first
    rec.add_variants("first", [VARIANTS["first"][0], "F ER S"])  # a repeat is skipped, never re-added
    rec.add_variants("subtask", ["S AH B T AA S K"])  # a word the dictionary lacks is added first
    assert rec.added_words["first(22)"] == ("F ER S", "variant") and "first(23)" not in rec.added_words
    assert rec.added_words["subtask"][1] == "teachbot" and rec.added_words["subtask(21)"][1] == "variant"
    rec.set_grammar("#JSGF V1.0;\ngrammar t;\npublic <u> = first step | next step | the first subtask;\n", "g")
    assert rec.accepts("first step") and rec.accepts("the first subtask")
    plain = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, variants={}))
    assert "first(21)" not in plain.added_words


def test_espeak_accents_give_their_own_pronunciations():
    """From the committed table of espeak-ng's accents (the same with or without espeak-ng installed)."""
    from teachbot.hardware.audio.pronounce import accent_pronunciations

    british = accent_pronunciations(["pour", "first", "stop", "two words"], "en-gb")
    assert british["pour"] == "P AO"  # non-rhotic, unlike the dictionary's P AO R
    assert british["first"] == "F ER S T" and "two words" not in british
    assert accent_pronunciations(["first"], "en-us-nyc")["first"] != british["first"]
    assert accent_pronunciations([], "en-gb") == {}


def test_the_accent_table_is_what_espeak_says(monkeypatch):
    """Where espeak-ng is installed, the committed table agrees with it (else: rewrite the table, see
    ``pronounce.ACCENT_TABLE``); where it is not, words outside the table get no accent variant."""
    import shutil

    from teachbot.hardware.audio import pronounce

    words = ["pour", "subtask", "placemat", "teleoperation"]
    table = pronounce.accent_pronunciations(words, "en-gb")
    if shutil.which("espeak-ng") or shutil.which("espeak"):
        assert pronounce.espeak_pronunciations(words, "en-gb") == table
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert pronounce.accent_pronunciations(["zorblax"], "en-gb") == {}
    assert pronounce.accent_pronunciations(words, "en-gb") == table


def test_accent_variants_are_added_where_they_differ_from_the_dictionary():
    jsgf = "#JSGF V1.0;\ngrammar p;\npublic <u> = start to pour to (left | right) | stop;\n"
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, accent_voices=("en-gb",)))
    rec.set_grammar(jsgf, "pour")
    assert rec.added_words["pour(21)"] == ("P AO", "variant")
    assert not any(w.startswith("stop(") for w in rec.added_words)  # en-gb says it as the dictionary does
    assert rec.accepts("start to pour to left")
    plain = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None, accent_voices=()))
    plain.set_grammar(jsgf, "pour")
    assert "pour(21)" not in plain.added_words


def test_the_accent_table_holds_every_word_the_stage_grammars_and_the_vocabulary_have():
    """The committed table must cover every word teachbot's speech grammars hold with the bundled names, and every
    word of the vocabulary files: a word it lacks gets its accent variants only where espeak-ng is installed, so
    recognition (and a transcript's replay) would differ on a machine without it."""
    from teachbot.grammar import load_grammar
    from teachbot.grammar.vocabulary import Vocabulary
    from teachbot.hardware.audio import pronounce
    from teachbot.hardware.audio.pocketsphinx_engine import ACCENT_VOICES, PocketSphinxRecognizer
    from teachbot.speech.evaluation import default_names
    from teachbot.speech.understanding import SpeechInput
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()
    rec = PocketSphinxRecognizer()
    speech = SpeechInput(grammar, rec, names=default_names())
    for stage in ("greeting", "background", "introduction", "stepwise", "demonstration", "learning", "practice"):
        speech.set_stage(stage)
    words = set(rec._accented) | {w for w in Vocabulary.load().all_words() if pronounce.valid_word(w)}
    assert {"placemat", "screwdriver", "colander"} <= words  # the grammar's own words and the vocabulary's
    table = pronounce._accent_table()
    for voice in ACCENT_VOICES:
        assert sorted(words - set(table.get(voice, {}))) == []
