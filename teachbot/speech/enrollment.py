"""Learning a teacher's voice once: recordings of known sentences → a voice profile (an MLLR transform).

``Enrollment.add`` aligns one recording to the sentence it should say (a recording of something else is
refused, not learned from); ``Enrollment.finish`` estimates the transform
(``hardware.audio.speaker_adaptation``), writes it, and says how much better the model then fits the
teacher's own recordings. A recognizer started with the profile (``--voice-profile``) hears that teacher with
the adapted model.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from teachbot.hardware.audio.microphone import AudioSource, EndpointerConfig, Listener, UtteranceRecorder
from teachbot.hardware.audio.speaker_adaptation import (MIN_FRAMES, AcousticModel, AdaptationError, AlignedFrames,
                                                        Aligner, EnrollmentUtterance, estimate)

ENROLLMENT_SENTENCES: tuple[str, ...] = (
    "please open your hand slowly and wait for me",
    "the yellow cup is standing next to the big plate",
    "move the bottle a little closer to the edge",
    "now turn the wrist until the handle points at me",
    "lift the knife and put it beside the fork",
    "we will practise the whole task once more tomorrow",
    "pour the water carefully into the glass on the left",
    "could you show me what you have learned so far",
    "the red box belongs on the shelf above the table",
    "stop moving when you are right above the bowl",
    "grasp the spoon by its thin end and raise it",
    "that was almost perfect but a bit too fast",
    "go back to the start and try it again",
    "the green towel lies under the heavy pan",
    "every morning the robot checks all of its joints",
    "bring the jar down and set it on the mat",
    "this time keep the gripper closed until i say so",
    "there are seven objects on the wooden board",
    "follow my hand while i show you the motion",
    "turn the cap to the right and then pull it off",
    "the blue pencil rolled behind the white bowl",
    "hold still for a moment so i can check the position",
    "place the plate in the middle of the placemat",
    "remember that the cup must never be tilted",
    "which tools do you already know about",
)
"""What a teacher reads to enroll: everyday and workshop words in sentences of the kind said to the robot, none
of them a command of the grammar, with every English sound in several contexts; every word is in PocketSphinx's
dictionary (a test checks)."""


@dataclass(frozen=True)
class EnrollmentResult:
    profile: Path
    used: int
    refused: tuple[str, ...]
    speech_s: float
    fit_before: float
    fit_after: float
    """PocketSphinx's alignment score per frame of the recordings without and with the profile (higher fits
    better)."""


@dataclass
class Enrollment:
    """Collects aligned recordings of one teacher; ``model``/``min_frames`` for other models and for tests."""

    model: AcousticModel | None = None
    min_frames: int = MIN_FRAMES
    _aligned: list[AlignedFrames] = field(default_factory=list, init=False, repr=False)
    _utterances: list[EnrollmentUtterance] = field(default_factory=list, init=False, repr=False)
    _refused: list[str] = field(default_factory=list, init=False, repr=False)
    _aligner: Aligner | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.model is None:
            self.model = AcousticModel.load()
        self._aligner = Aligner(self.model)

    def missing_words(self, text: str) -> list[str]:
        return self._aligner.missing_words(text)

    def add(self, samples: np.ndarray, text: str) -> bool:
        """One recording (n,) int16 at 16 kHz of ``text``; False (and nothing learned) when it does not
        align to that sentence."""
        text = " ".join(text.lower().split())
        if not text or self.missing_words(text):
            self._refused.append(text)
            return False
        utterance = EnrollmentUtterance(np.asarray(samples, dtype=np.int16), text)
        aligned = self._aligner.align(utterance)
        if aligned is None:
            self._refused.append(text)
            return False
        self._aligned.append(aligned)
        self._utterances.append(utterance)
        return True

    @property
    def speech_s(self) -> float:
        return sum(len(a.senone) for a in self._aligned) / 100.0

    def finish(self, profile: str | Path) -> EnrollmentResult:
        """Estimate and write the voice profile; ``AdaptationError`` when the recordings are too few.

        One pass: aligning again with the adapted model and estimating again (EM) was measured worse on the
        calibration voices (``speaker_adaptation.MEASURED``)."""
        transform = estimate(self.model, self._aligned, min_frames=self.min_frames)
        path = transform.write(profile)
        adapted = Aligner(self.model, mllr=str(path))
        after = [adapted.align(u) for u in self._utterances]
        before = float(np.mean([a.score for a in self._aligned]))
        fit_after = float(np.mean([a.score for a in after if a is not None])) if any(after) else float("nan")
        return EnrollmentResult(path, len(self._aligned), tuple(self._refused), self.speech_s, before, fit_after)


def read_recordings_list(folder: Path) -> list[tuple[Path, str]]:
    """``sentences.txt`` in ``folder``: one ``FILE<TAB>sentence`` per line (FILE relative to the folder)."""
    listing = folder / "sentences.txt"
    if not listing.is_file():
        raise AdaptationError(f"{folder} has no sentences.txt (one line per recording: the file, a tab, the "
                              f"sentence it says).")
    out = []
    try:
        with listing.open(newline="", encoding="utf-8") as fh:
            for n, row in enumerate(csv.reader(fh, delimiter="\t"), start=1):
                if not row or not row[0].strip() or row[0].startswith("#"):
                    continue
                if len(row) != 2 or not row[1].strip():
                    raise AdaptationError(f"line {n} of {listing} is not 'FILE<TAB>sentence'.")
                out.append((folder / row[0].strip(), row[1].strip()))
    except UnicodeDecodeError:
        raise AdaptationError(f"{listing} is not UTF-8 text.") from None
    return out


def record_sentences(open_source: Callable[[], AudioSource], sentences: Iterable[str], enrollment: Enrollment,
                     say: Callable[[str], None], *, attempts: int = 2,
                     endpointer: EndpointerConfig | None = None) -> None:
    """Ask for each sentence in turn, hear it from a fresh ``open_source()`` (the microphone, or a file) and
    add it to ``enrollment``; a sentence not heard, or heard as something else, is asked for once more and
    then left out."""
    for sentence in sentences:
        for attempt in range(attempts):
            say(f'Please say: "{sentence}"' if attempt == 0 else f'Once more, please: "{sentence}"')
            recorder = UtteranceRecorder()
            heard = Listener(recorder, endpointer=endpointer).listen_once(open_source())
            if heard is None or recorder.last is None or len(recorder.last) == 0:
                say("I heard nothing.")
                continue
            if enrollment.add(recorder.last, sentence):
                break
            say("That did not sound like the sentence.")
