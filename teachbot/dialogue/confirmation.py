"""Confirmation policies for the task introduction (§7.1.1.2 and beyond the reference).

``always``: every answer is read back with "is this right?", as in the reference.
``adaptive``: after ``streak`` positive confirmations in a row the robot reads answers
back without asking; any correction ("no, that is wrong") brings the question back.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ConfirmationPolicy:
    mode: str = "adaptive"
    streak: int = 2
    _positives: int = 0

    def should_confirm(self) -> bool:
        return self.mode == "always" or self._positives < self.streak

    def confirmed(self) -> None:
        self._positives += 1

    def rejected(self) -> None:
        self._positives = 0
