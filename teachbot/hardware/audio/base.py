"""The audio interfaces the dialogue talks to, and the values they exchange.

Nothing here imports a speech engine: the engines live in their own modules and
are imported when one is built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Protocol, runtime_checkable

from teachbot.errors import TeachbotError


class AudioError(TeachbotError):
    """Something in the audio chain cannot work; the message is one complete sentence."""


class AudioUnavailable(AudioError):
    """A speech engine, an audio device or a model is missing; teachbot falls back to text."""


@dataclass(frozen=True)
class Timings:
    """Where the time of one recognition went (seconds).

    ``audio_s``: length of the audio decoded; ``decode_s``: processor time spent
    feeding it to the engine; ``finalize_s``: from the last sample handed over to
    the result (the latency the teacher feels after the endpointer has fired);
    ``end_of_speech_s``: from the end of the speech in the audio to the result,
    endpointing included (only known when a listener cut the utterance).
    """

    audio_s: float = 0.0
    decode_s: float = 0.0
    finalize_s: float = 0.0
    end_of_speech_s: float | None = None

    @property
    def rtf(self) -> float:
        """Real-time factor: processing time per second of audio."""
        return (self.decode_s + self.finalize_s) / self.audio_s if self.audio_s > 0 else 0.0


@dataclass(frozen=True)
class Recognition:
    """One recognized utterance.

    ``text`` is the accepted word sequence (lower case) or ``None`` when the
    utterance was rejected; ``hypothesis`` is what the engine proposed before
    rejection (``None`` if it proposed nothing); ``rejected`` says why:
    ``"no_hypothesis"``, ``"grammar"`` (a partial path the grammar does not
    accept), ``"low_score"`` (under the calibrated threshold), ``"speech_outside_words"`` (more loud
    speech outside the hypothesis' words than one speaker's sentence leaves), ``"too_long"`` or ``None``.
    ``score`` is the engine's confidence: for PocketSphinx ln(path score) per
    10 ms frame (0 is perfect, more negative is worse), for Vosk the mean word
    confidence. ``contested``: the engine's N-best list holds another word
    sequence than the hypothesis (PocketSphinx; such a hypothesis must score
    higher to be accepted; looked up only where it can decide, see
    ``PocketSphinxConfig.min_score_contested``).
    """

    text: str | None
    score: float = float("-inf")
    hypothesis: str | None = None
    rejected: str | None = None
    grammar: str = ""
    contested: bool = False
    timings: Timings = field(default_factory=Timings)
    word_share: float | None = None
    """The share of the utterance's frames that the hypothesis' words take (the rest is silence and fillers);
    ``None`` where the engine does not say."""
    threshold: float | None = None
    """The score threshold the engine applied to this utterance (``None``: none), so that ``score - threshold``
    is the margin by which it passed or failed."""
    snr_db: float | None = None
    """How far the utterance's speech stands above its background (``signal.LevelMeter.snr_db``, dB); ``None``
    where the engine does not measure it."""
    speech_outside_words: float | None = None
    """The share of the utterance's frames that are loud (within ``PocketSphinxConfig.loud_within_db`` of its
    speech level) but lie outside the hypothesis' words: speech the hypothesis does not account for, as when
    other people talk over or around a sentence the grammar was forced onto; ``None`` where the engine does not
    say."""
    second_pass: str | None = None
    """Which second pass on the same audio accepted it (``"again"``: the same grammar with the whole
    utterance's cepstral mean, ``"expected"``: what the dialogue waits for); ``None``: the first pass."""

    @property
    def accepted(self) -> bool:
        return self.text is not None


@runtime_checkable
class Recognizer(Protocol):
    """A grammar-constrained recognizer of 16 kHz mono 16-bit audio.

    A recognizer holds named grammars (JSGF text); ``use`` selects the active
    one. Audio is fed with ``start``/``feed``/``finish`` (streaming) or given whole
    to ``recognize``.
    """

    sample_rate: int

    def set_grammar(self, jsgf: str, name: str = "main") -> None: ...

    def use(self, name: str) -> None: ...

    @property
    def active_grammar(self) -> str: ...

    def add_words(self, words: Iterable[str]) -> list[str]: ...

    def accepts(self, words: str, name: str | None = None) -> bool: ...

    def start(self) -> None: ...

    def feed(self, data: bytes) -> None: ...

    def finish(self) -> Recognition: ...

    def recognize(self, data: bytes) -> Recognition: ...


@runtime_checkable
class Speaker(Protocol):
    """Speech out. The caller prints every line itself; a speaker only voices it.

    ``speak`` returns at once and the speech plays in the background;
    ``is_speaking`` is true while it plays; ``stop`` cuts it off; ``wait`` blocks
    until it has finished.
    """

    @property
    def is_speaking(self) -> bool: ...

    def speak(self, text: str) -> None: ...

    def stop(self) -> None: ...

    def wait(self, timeout: float | None = None) -> bool: ...
