"""Every benchmark's --quick mode runs and prints one JSON object with the brief's keys, so a broken
benchmark cannot land (adaptation, robustness and segmentation have their own tests of it)."""

import json

import pytest

from teachbot.cli import main

BRIEF_KEYS = {
    "dialogue": {"lay_out_table": ("reference_minimum", "always", "adaptive"),
                 "pour_liquid": ("reference_minimum", "always", "adaptive")},
    "sim": {"": ("steps_per_s", "real_time_factor", "real_time_factor_beads")},
    "latency": {"": ("reply_ms", "feedback_control_periods")},
}


@pytest.mark.parametrize("name", sorted(BRIEF_KEYS))
def test_quick_mode_prints_the_briefs_keys(name, capsys):
    assert main(["bench", name, "--quick", "--json"]) == 0
    out = capsys.readouterr().out
    result = json.loads(out)  # exactly one JSON object on stdout
    assert out.count("\n") == 1
    for block, keys in BRIEF_KEYS[name].items():
        entry = result[block] if block else result
        assert set(keys) <= set(entry), (name, block, sorted(entry))
    if name == "dialogue":
        assert result["lay_out_table"]["adaptive"] < result["lay_out_table"]["always"]
        misheard = result["misheard"]
        assert misheard["channel"] == "confusion" and misheard["seeds"] >= 1
        for task in ("lay_out_table", "pour_liquid"):
            for policy in ("always", "adaptive"):
                cells = misheard["tasks"][task][policy]
                assert cells["clean"]["trees_exactly_right"] == 1.0 and cells["clean"]["misheard_per_run"] == 0
                noisy = cells["errors_20_miss_0"]
                assert noisy["misheard_per_run"] > 0  # the channel did mishear ...
                assert noisy["responses"] > cells["clean"]["responses"]  # ... and putting it right cost responses
                assert {"errors_5_miss_10", "errors_10_miss_0", "errors_10_miss_10_passing"} <= set(cells)
            paired = misheard["paired"][task]["errors_20_miss_0"]["adaptive"]  # adaptive minus always, same draws
            assert paired["stored_errors"]["runs"] == misheard["seeds"] and paired["responses"]["mean"] < 0
    if name == "sim":
        assert result["steps_per_s"] > 0 and result["real_time_factor_beads"] > 0
    if name == "latency":
        assert result["reply_ms"] > 0 and result["utterances"] > 20
