"""Confirmation policies for the task introduction (§7.1.1.2 and beyond the reference).

``always``: every answer is read back with "is this right?", as in the reference.

``adaptive``: after ``streak`` positive confirmations in a row the robot reads answers back without asking, and
the teacher can still take a read-back answer back ("no, that is wrong"). Speech makes mistakes, and the
read-back is where a teacher catches them (§7.1.2.4), so the policy also listens to how an answer was heard
(``intents.Hearing``):

- a spoken answer the recognizer accepted with low confidence is always confirmed, however long the streak. The
  confidence is the margin by which the answer's score passed the threshold the recognizer applied to that
  utterance (``Hearing.margin``; the threshold follows the utterance's SNR, so a raw score means different things
  in different noise): under ``low_margin`` it counts as unsure. Where the engine applied no threshold the raw
  score is compared with ``low_score`` instead; an answer with neither counts as unsure;
- an answer that changes the tree's shape (a step count, "it is a primitive subtask") is confirmed more readily:
  its bar is the higher ``low_margin_shape`` (``low_score_shape``), because a wrong count adds or drops whole
  subtrees, which cost far more to notice and repair than a name read back;
- a caught misrecognition (a read-back the teacher takes back) returns the policy to explicit confirmation for
  the next ``after_correction`` answers;
- typed input counts as confident.

The bars are read from the calibration voices' block of ``teachbot/data/speech_confusions.json``
(``LOW_MARGIN_MEASURED``), never from the held-out block that ``teachbot bench dialogue`` samples its misheard
teacher from; which bars and ``after_correction`` were chosen on tuning seeds only (``bench.misheard_tune``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from teachbot.intents import TYPED, Hearing

LOW_SCORE = -0.0028
"""ln(path score) per frame (PocketSphinx) under which an accepted spoken answer counts as unsure."""
LOW_SCORE_SHAPE = -0.00257
"""The same for answers that change the tree's shape (step counts): a higher bar, so more of them are asked."""
LOW_SCORE_MEASURED = """
Read from the calibration block of ``teachbot/data/speech_confusions.json`` (espeak-ng en-us@150 and en-gb@165,
noise floor and 20 dB SNR; the 27 sentences of the dialogue bench's teacher through the introduction stage's
grammar; 108 clips: 42 heard right, 15 accepted with another meaning, 51 rejected). Rule, fixed before any
dialogue run: ``LOW_SCORE`` lies between the scores that put 60 % of the accepted wrong recognitions under it
(-0.002798; it also puts 36 % of the right ones under it), ``LOW_SCORE_SHAPE`` 90 % (-0.002568: 93 % of the wrong,
52 % of the right). The scores separate right from wrong only weakly, so the bar costs questions.
"""

SHAPE_FIELDS = frozenset({"steps"})


LOW_MARGIN: float | None = 2.37e-5
"""Margin over the recognizer's threshold for the utterance (``Hearing.margin``, ln(path score) per frame) under
which an accepted spoken answer counts as unsure; ``None``: the margin is not used (see ``LOW_SCORE``)."""
LOW_MARGIN_SHAPE: float | None = 4.68e-5
"""The same for answers that change the tree's shape (step counts): a higher bar, so more of them are asked."""
LOW_MARGIN_MEASURED = """
Calibration block of ``teachbot/data/speech_confusions.json`` (espeak-ng en-us@150 and en-gb@165, noise floor and
20 dB SNR, the 27 sentences of the dialogue bench's teacher through the introduction grammar with the thresholds
by SNR; 108 clips, measured 2026-12-23 20:42 UTC at commit 1c106fb: 41 heard right, 15 accepted with another
meaning, 52 rejected). A bar is named by the share of the right calibration answers under it (``misheard_tune.
calibration_bar``: midway between two measured margins): ``LOW_MARGIN`` 1 in 40 (2.37e-5: 1 of the 41 right, 0 of
the 15 wrong), ``LOW_MARGIN_SHAPE`` 1 in 20 (4.68e-5: 2 of 41 right, 2 of 15 wrong). Chosen with
``python -m teachbot.bench.misheard_tune`` on tuning seeds 0-29 (Lay out Table, 10 % utterance errors, the
teacher catching every wrong read-back; the reported seeds are 1000 on): the widest bars tried whose responses
stayed near 1.25 x the typed count (a margin under the 1.3 target). Responses on those seeds: no bar 30.4;
1 in 40 / 1 in 20: 32.6 (1.25 x); 1 in 40 / 1 in 10: 32.6; 1 in 20 / 1 in 7: 33.4 (1.28 x); 1 in 10 / 1 in 5:
33.4 (25 seeds) to 34.5 (30 seeds, other channel pools). The margin separates right from wrong answers poorly
(on the held-out voices, which choose nothing: wrong answers 0.55e-4 to 16e-4 over the threshold, right ones
0.32e-4 to 17e-4), so a wider bar buys few caught errors for many questions; what the bar does catch is the
answer that only just passed (``transcripts/unsure_answer_confirmed``: 3.6e-8 over its threshold).
After a caught mishearing 1 or 3 explicit answers cost the same within 0.1-0.4 responses (tuning seeds, 10 and
20 % errors), so the more careful 3 stayed.
"""


@dataclass
class ConfirmationPolicy:
    mode: str = "adaptive"
    streak: int = 2
    low_score: float | None = LOW_SCORE
    low_score_shape: float | None = LOW_SCORE_SHAPE
    after_correction: int = 3
    low_margin: float | None = LOW_MARGIN
    low_margin_shape: float | None = LOW_MARGIN_SHAPE
    _positives: int = 0
    _explicit_left: int = 0

    def should_confirm(self, fields: Iterable[str] = (), hearing: Hearing = TYPED) -> bool:
        """Ask "is this right?" for an answer giving ``fields`` ("name", "steps", "hand") heard as ``hearing``."""
        if self.mode == "always":
            return True
        if self.unsure(fields, hearing):
            return True
        return self._explicit_left > 0 or self._positives < self.streak

    def unsure(self, fields: Iterable[str] = (), hearing: Hearing = TYPED) -> bool:
        """A spoken answer heard with too little confidence to be read back without asking."""
        if not hearing.spoken:
            return False
        shape = any(f in SHAPE_FIELDS for f in fields)
        margin_bar = self.low_margin_shape if shape else self.low_margin
        if margin_bar is not None and hearing.margin is not None:
            return hearing.margin < margin_bar
        bar = self.low_score_shape if shape else self.low_score
        if bar is None and margin_bar is None:
            return False
        if bar is None:  # a margin bar, but the engine applied no threshold: the answer counts as unsure
            return True
        return hearing.score is None or hearing.score < bar

    def confirmed(self) -> None:
        self._positives += 1
        self._explicit_left = max(0, self._explicit_left - 1)

    def rejected(self, misheard: bool = False) -> None:
        """A "no": the streak starts again; ``misheard`` (a read-back answer taken back) also asks the next
        ``after_correction`` answers explicitly."""
        self._positives = 0
        if misheard and self.mode != "always":
            self._explicit_left = self.after_correction
