"""`teachbot bench robustness --quick`: well-formed, and every probe family survives."""

import json

from teachbot.cli import main

FAMILIES = ("fuzz", "kills", "database", "files", "udp", "safety")


def test_bench_robustness_quick_gives_every_family_and_nothing_breaks(capsys):
    assert main(["bench", "robustness", "--quick", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for family in FAMILIES:
        assert {"tried", "survived", "seconds"} <= set(result[family]), family
        assert result[family]["tried"] > 0
        assert result[family]["survived"] == result[family]["tried"], (family, result[family])
    assert result["safety"]["unsafe_reached"] == 0
    assert result["kills"]["during_creation"] >= 1
