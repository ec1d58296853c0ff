"""``@expect`` lines of transcripts: physical outcomes checked in the simulator when reached.

    @expect knife on placemat                      rests on it (touching, not held, above it)
    @expect knife on placemat within 10 mm 3 deg   … and its pose on the placemat is within 10 mm
                                                   and 3° of the taught one (the demonstration's end)
    @expect beads in cup >= 80%                    at least that share of the beads is in the cup
    @expect bottle upright                         stands (leaning at most 10°) on something

The line is parsed by a small Lark grammar into an :class:`Expectation`; :meth:`Expectation.judge`
asks the workcell's examiner (``RobotSide.placement``, ``beads_fraction``, ``tilt``) and says what
it measured, which a failed replay prints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lark import Lark, Transformer
from lark.exceptions import LarkError

from teachbot.errors import TeachbotError

_GRAMMAR = r"""
?start: placed | beads | upright
placed: NAME "on" NAME tolerance?
tolerance: "within" NUMBER "mm" (NUMBER "deg")?
beads: "beads" "in" NAME ">=" NUMBER "%"?
upright: NAME "upright"
NAME: /[a-z][a-z_]*/
NUMBER: /[0-9]+(\.[0-9]+)?/
%import common.WS
%ignore WS
"""
UPRIGHT_MAX_TILT_DEG = 10.0


@dataclass(frozen=True)
class Expectation:
    kind: str  # "on" | "beads" | "upright"
    obj: str
    target: str | None = None
    within_mm: float | None = None
    within_deg: float | None = None
    at_least: float | None = None  # beads: the share (0..1)

    def judge(self, examiner: Any) -> tuple[bool, str]:
        """(passed, what was measured) against the workcell's ground truth."""
        if self.kind == "beads":
            share = examiner.beads_fraction(self.obj)
            return share >= self.at_least - 1e-9, f"{share * 100:.0f}% of the beads in the {self.obj}"
        if self.kind == "upright":
            lean, supported = examiner.tilt(self.obj)
            ok = lean <= UPRIGHT_MAX_TILT_DEG and supported
            return ok, f"the {self.obj} leans {lean:.1f} deg" + ("" if supported else " and is not standing")
        place = examiner.placement(self.obj, self.target)
        where = (f"the {self.obj} {'rests' if place.resting else 'does not rest'} on the {self.target} "
                 f"({place.height_mm:.0f} mm above its frame)")
        if not place.resting:
            return False, where
        if self.within_mm is None:
            return True, where
        if place.position_mm is None:
            return False, where + ", and there is no taught placement to compare with (no demonstration yet)"
        measured = f"{where}, {place.position_mm:.1f} mm and {place.yaw_deg:.1f} deg from the taught placement"
        ok = place.position_mm <= self.within_mm and (self.within_deg is None or place.yaw_deg <= self.within_deg)
        return ok, measured


class _Build(Transformer):
    def placed(self, items):
        obj, target, *tolerance = items
        mm, deg = tolerance[0] if tolerance else (None, None)
        return Expectation("on", str(obj), str(target), mm, deg)

    def tolerance(self, items):
        return float(items[0]), (float(items[1]) if len(items) > 1 else None)

    def beads(self, items):
        share = float(items[1]) / 100.0
        if not 0.0 <= share <= 1.0:
            raise ValueError("a share of beads is from 0 to 100%")
        return Expectation("beads", str(items[0]), at_least=share)

    def upright(self, items):
        return Expectation("upright", str(items[0]))


_PARSER = Lark(_GRAMMAR, parser="lalr")


def parse_expectation(text: str) -> Expectation:
    """The expectation of an ``@expect`` line; :class:`TeachbotError` saying the forms otherwise."""
    try:
        return _Build().transform(_PARSER.parse(text.strip().lower()))
    except (LarkError, ValueError):
        raise TeachbotError("@expect takes 'X on Y', 'X on Y within N mm M deg', 'beads in Y >= N%' or "
                            f"'X upright', not {text.strip()!r}") from None
