"""Confirmation policies for the task introduction (§7.1.1.2 and beyond the reference).

``always``: every answer is read back with "is this right?", as in the reference.

``adaptive``: after ``streak`` positive confirmations in a row the robot reads answers back without asking, and
the teacher can still take a read-back answer back ("no, that is wrong"). Speech makes mistakes, and the
read-back is where a teacher catches them (§7.1.2.4), so the policy also listens to how an answer was heard
(``intents.Hearing``):

- a spoken answer the recognizer accepted with low confidence (score under ``low_score``, or no score) is always
  confirmed, however long the streak;
- an answer that changes the tree's shape (a step count, "it is a primitive subtask") is confirmed more readily:
  its bar is the higher ``low_score_shape``, because a wrong count adds or drops whole subtrees, which cost far
  more to notice and repair than a name read back;
- a caught misrecognition (a read-back the teacher takes back) returns the policy to explicit confirmation for
  the next ``after_correction`` answers;
- typed input counts as confident.

The thresholds are read from the calibration voices' block of ``teachbot/data/speech_confusions.json``
(``LOW_SCORE_MEASURED``), never from the held-out block that ``teachbot bench dialogue`` samples its misheard
teacher from.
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


LOW_MARGIN: float | None = None
"""Margin over the recognizer's threshold for the utterance (``Hearing.margin``) under which an accepted spoken
answer counts as unsure; ``None``: the margin is not used (see ``LOW_SCORE``)."""
LOW_MARGIN_SHAPE: float | None = None
"""The same for step counts."""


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
