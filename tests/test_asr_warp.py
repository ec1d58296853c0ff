"""The frequency-warp look (``bench.asr_warp``): its separation figures, the best warp per utterance, and that a
warp factor reaches PocketSphinx's front end."""

from __future__ import annotations

import pytest

from teachbot.bench.asr_warp import REJECTED, best_of, separation


def _row(warp, sentence, score, *, in_grammar=True, intent_ok=True):
    return {"warp": warp, "voice": "en-us@150", "noise": "floor", "sentence": sentence, "in_grammar": in_grammar,
            "score": score, "intent_ok": intent_ok, "accepted": True, "hypothesis": sentence}


def test_separation_counts_right_intents_over_the_rejecting_threshold():
    oog = [_row(1.0, f"o{k}", -0.004 - 0.0001 * k, in_grammar=False, intent_ok=False) for k in range(20)]
    ins = [_row(1.0, "a", -0.0020), _row(1.0, "b", -0.0030), _row(1.0, "c", -0.00505),
           _row(1.0, "d", -0.0010, intent_ok=False)]
    s = separation(ins + oog)
    # 95 % of 20 rejected: the threshold is the 19th lowest out-of-grammar score, -0.0041; "c" is under it and
    # "d" has the wrong intent
    assert s["threshold"] == pytest.approx(-0.0041)
    assert s["intent_at_rejection"] == pytest.approx(2 / 4)
    assert s["auc"] == pytest.approx((3 * 20 + 9) / (4 * 20))  # "c" is over 9 of the 20 out-of-grammar scores
    assert separation(ins)["auc"] is None


def test_best_of_takes_the_best_scoring_warp_of_each_utterance_among_those_given():
    rows = [_row(0.96, "a", -0.0021), _row(1.0, "a", -0.0022), _row(1.12, "a", -0.0019),
            _row(0.96, "b", REJECTED), _row(1.0, "b", -0.0030), _row(1.12, "b", -0.0040),
            _row(1.0, "x", -0.0035, in_grammar=False, intent_ok=False),
            _row(1.12, "x", -0.0031, in_grammar=False, intent_ok=False)]
    chosen = {r["sentence"]: r["warp"] for r in best_of(rows, (0.96, 1.0, 1.12))}
    assert chosen == {"a": 1.12, "b": 1.0, "x": 1.12}
    assert {r["sentence"]: r["warp"] for r in best_of(rows, (0.96, 1.0))} == {"a": 0.96, "b": 1.0, "x": 1.0}


def test_a_warp_factor_reaches_the_front_end():
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer

    rec = PocketSphinxRecognizer(PocketSphinxConfig(decoder_options={"warp_type": "inverse_linear",
                                                                     "warp_params": "1.08"}))
    config = rec._decoder.config
    assert config["warp_type"] == "inverse_linear"
    assert float(config["warp_params"]) == pytest.approx(1.08)
