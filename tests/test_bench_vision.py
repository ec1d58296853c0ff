"""`teachbot bench vision --quick`: well-formed JSON with the brief's keys and sane figures,
so a broken benchmark cannot land."""

import json
import math

from teachbot.cli import main

KEYS = ("detection_rate", "identification_rate", "position_error_mm", "yaw_error_deg", "unknown_named")


def test_bench_vision_quick_gives_the_briefs_keys_per_family_and_noise_off(capsys):
    assert main(["bench", "vision", "--quick", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for figures in (result, result["noise_off"], *result["families"].values()):
        assert set(KEYS) <= set(figures)
        assert 0.0 <= figures["detection_rate"] <= 1.0 and 0.0 <= figures["identification_rate"] <= 1.0
        assert isinstance(figures["unknown_named"], int) and figures["unknown_named"] >= 0
        assert math.isfinite(figures["position_error_mm"]) and 0.0 < figures["position_error_mm"] < 50.0
        assert math.isfinite(figures["yaw_error_deg"]) and 0.0 <= figures["yaw_error_deg"] < 90.0
    assert result["quick"] is True and result["setups"] >= 1
    assert result["unknown_objects"] >= 1  # the quick setup holds the distractor
    assert result["objects"] == sum(len(s["objects"]) for s in result["per_setup"])
