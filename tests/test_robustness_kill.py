"""A teaching killed at random moments loses nothing it had confirmed and resumes where it was.

The teaching (exploration, introduction, a teleoperated demonstration and learning, from
``transcripts/demonstration_lay_out_table.transcript``) runs as its own process
(``teachbot.bench.robustness_driver``), first uncut, printing what the knowledge base holds
after every turn, then again and again, killed with SIGKILL at moments chosen from what it
prints: while it creates and seeds the knowledge base, twice inside the learning turn, and
inside turns chosen at random (a seeded draw). After each kill the base must open, hold its
seed knowledge, hold every fact of the last turn that had finished and nothing that the next
turn would not have written, and the robot must offer to resume the right task in the right
stage (``teachbot.bench.robustness.check_killed``).
"""

from __future__ import annotations

import random
from concurrent.futures import ThreadPoolExecutor

import pytest

from teachbot.bench.robustness import check_killed, kill_moments, run_driver, uncut_run


@pytest.fixture(scope="module")
def uncut(tmp_path_factory):
    return uncut_run(tmp_path_factory.mktemp("uncut") / "kb.sqlite")


def test_the_uncut_run_confirms_answers_and_learns(uncut):
    last = uncut["states"][max(uncut["states"])]
    assert ["learned_motion"] in last and ["name", [], "lay out table"] in last
    assert uncut["learning"] in uncut["began"]


def test_a_killed_teaching_keeps_every_confirmed_answer_and_resumes_right(uncut, tmp_path):
    kills = kill_moments(uncut, 7, random.Random(17))
    assert sum(k[0] == "OPENING" for k in kills) == 2
    assert sum(k[:2] == ("BEGIN", uncut["learning"]) for k in kills) >= 2

    dbs = [tmp_path / f"kb{n}.sqlite" for n in range(len(kills))]
    # two teachings run at a time (each its own process and base: the machine has two cores); each base is
    # then checked here, one after another
    with ThreadPoolExecutor(max_workers=2) as pool:
        outputs = list(pool.map(lambda n: run_driver(dbs[n], kill=kills[n]), range(len(kills))))
    for db, kill, lines in zip(dbs, kills, outputs):
        problem = check_killed(db, lines, uncut)
        assert problem is None, f"killed {kill[2]:.2f} s after {kill[0]} {kill[1]}: {problem}"
