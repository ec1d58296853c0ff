"""Speech out: synthesizers (text → clip) and speakers (play in the background, stoppable).

The caller prints every line the robot says; a speaker only voices it. When
there is no text-to-speech engine or no audio output, ``make_speaker`` returns
a ``SilentSpeaker`` and a one-line explanation, never an exception.

pyttsx3 quirks handled here (pyttsx3 2.99, espeak-ng driver): ``save_to_file``
prints "Audio saved to …" on stdout, and after one ``save_to_file`` a later
``say`` writes into that file instead of playing. teachbot therefore never
calls ``say``: it synthesizes to a temporary file (the message filtered out of
stdout, the driver's pending file name cleared) and plays the clip itself
through sounddevice, which can be cut off when the teacher says "stop".
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from teachbot.hardware.audio.base import AudioError, AudioUnavailable
from teachbot.hardware.audio.signal import Clip, read_wav, write_wav


class Synthesizer(Protocol):
    def synthesize(self, text: str) -> Clip: ...


RECORDINGS_ENV = "TEACHBOT_SYNTH_RECORDINGS"
"""Names a folder of recorded synthesizer output: where it holds a clip of exactly this engine, voice, rate,
pitch and text (``recording_path``), espeak-ng and flite are not run, so tests that need synthesized speech run
on a machine without them (``tests/data/speech/recorded``). Where it lacks one, the engine synthesizes it (and,
with ``RECORD_ENV`` set to 1, stores it there)."""
RECORD_ENV = "TEACHBOT_SYNTH_RECORD"


def recording_path(folder: str | Path, engine: str, spec: "VoiceSpec", text: str) -> Path:
    """Where ``folder`` keeps the clip of ``text`` said by ``engine`` with ``spec`` (FLAC, at the engine's rate)."""
    import hashlib

    key = f"{engine}|{spec.voice}|{spec.rate_wpm}|{spec.pitch}|{text}".encode()
    digest = hashlib.sha1(key).hexdigest()[:12]
    return Path(folder) / f"{engine}_{spec.voice.replace('+', '_')}_{spec.rate_wpm}_{digest}.flac"


def _recorded(engine: str, spec: "VoiceSpec", text: str) -> Clip | None:
    folder = os.environ.get(RECORDINGS_ENV)
    if not folder:
        return None
    path = recording_path(folder, engine, spec, text)
    return read_wav(path) if path.is_file() else None


def _keep(engine: str, spec: "VoiceSpec", text: str, clip: Clip) -> Clip:
    folder = os.environ.get(RECORDINGS_ENV)
    if folder and os.environ.get(RECORD_ENV) == "1":
        import numpy as np
        import soundfile

        path = recording_path(folder, engine, spec, text)
        path.parent.mkdir(parents=True, exist_ok=True)
        soundfile.write(str(path), np.asarray(clip.samples, dtype=np.int16), clip.rate, format="FLAC")
    return clip


def _missing(engine: str, spec: "VoiceSpec", text: str, install: str) -> AudioUnavailable:
    return AudioUnavailable(f"{engine} is not installed ({install}), and no recording of voice '{spec.voice}' at "
                            f"{spec.rate_wpm} wpm saying '{text}' is kept in ${RECORDINGS_ENV}.")


@dataclass(frozen=True)
class VoiceSpec:
    """An espeak-ng voice (``en-us``, ``en-gb``, ``en-us+f3`` …) and a rate in words per minute."""

    voice: str = "en-us"
    rate_wpm: int = 175
    pitch: int = 50


class EspeakSynthesizer:
    """espeak-ng's command-line program (Debian package espeak-ng)."""

    def __init__(self, spec: VoiceSpec | None = None, *, executable: str | None = None) -> None:
        self.spec = spec or VoiceSpec()
        exe = executable or shutil.which("espeak-ng") or shutil.which("espeak")
        if not exe and not os.environ.get(RECORDINGS_ENV):
            raise AudioUnavailable("speech output needs espeak-ng (apt-get install espeak-ng).")
        self.executable = exe

    def synthesize(self, text: str) -> Clip:
        recorded = _recorded("espeak-ng", self.spec, text)
        if recorded is not None:
            return recorded
        if not self.executable:
            raise _missing("espeak-ng", self.spec, text, "apt-get install espeak-ng")
        with tempfile.TemporaryDirectory(prefix="teachbot-tts-") as tmp:
            path = Path(tmp) / "say.wav"
            self.to_wav(text, path)
            return _keep("espeak-ng", self.spec, text, read_wav(path))

    def to_wav(self, text: str, path: str | Path) -> Path:
        if not self.executable:
            raise AudioUnavailable("speech output needs espeak-ng (apt-get install espeak-ng).")
        cmd = [self.executable, "-v", self.spec.voice, "-s", str(self.spec.rate_wpm), "-p", str(self.spec.pitch),
               "-w", str(path), "--", text]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
        except (OSError, subprocess.SubprocessError) as exc:
            raise AudioError(f"espeak-ng could not run ({exc}).") from None
        if done.returncode != 0 or not Path(path).exists():
            raise AudioError(f"espeak-ng failed for voice '{self.spec.voice}': "
                             f"{' '.join(done.stderr.split()) or 'no output'}.")
        return Path(path)


class FliteSynthesizer:
    """Debian's ``flite`` (voices built from recorded speakers: awb, rms, slt, kal16); ``spec.voice`` names
    the voice, ``spec.rate_wpm`` sets the duration stretch (``FLITE_WPM`` at 1.0)."""

    FLITE_WPM = 150
    """Words per minute of flite's voices at their own pace (measured: "the next subtask is grasp knife", six
    words, 2.5 s with slt)."""

    def __init__(self, spec: VoiceSpec | None = None, *, executable: str | None = None) -> None:
        self.spec = spec or VoiceSpec("slt", 150)
        exe = executable or shutil.which("flite")
        if not exe and not os.environ.get(RECORDINGS_ENV):
            raise AudioUnavailable("flite is not installed (apt-get install flite).")
        self.executable = exe

    def synthesize(self, text: str) -> Clip:
        recorded = _recorded("flite", self.spec, text)
        if recorded is not None:
            return recorded
        if not self.executable:
            raise _missing("flite", self.spec, text, "apt-get install flite")
        with tempfile.TemporaryDirectory(prefix="teachbot-tts-") as tmp:
            path = Path(tmp) / "say.wav"
            stretch = self.FLITE_WPM / max(60, self.spec.rate_wpm)
            cmd = [self.executable, "-voice", self.spec.voice, "--setf", f"duration_stretch={stretch:.3f}",
                   "-t", text, "-o", str(path)]
            try:
                done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
            except (OSError, subprocess.SubprocessError) as exc:
                raise AudioError(f"flite could not run ({exc}).") from None
            if done.returncode != 0 or not path.exists():
                raise AudioError(f"flite failed for voice '{self.spec.voice}': "
                                 f"{' '.join(done.stderr.split()) or 'no output'}.")
            return _keep("flite", self.spec, text, read_wav(path))


class _DropSavedNotice(io.TextIOBase):
    """A stdout wrapper that swallows pyttsx3's "Audio saved to …" lines and passes the rest on."""

    def __init__(self, target) -> None:
        self.target = target
        self._swallow_newline = False

    def write(self, s: str) -> int:
        if s.startswith("Audio saved to "):
            self._swallow_newline = not s.endswith("\n")
            return len(s)
        if self._swallow_newline and s.startswith("\n"):
            self._swallow_newline = False
            s = s[1:]
            if not s:
                return 1
        self._swallow_newline = False
        return self.target.write(s)

    def flush(self) -> None:
        self.target.flush()


class Pyttsx3Synthesizer:
    """pyttsx3 (libespeak-ng on Linux), synthesizing to a temporary WAV file."""

    def __init__(self, spec: VoiceSpec | None = None) -> None:
        self.spec = spec or VoiceSpec()
        try:
            import pyttsx3
        except ImportError:
            raise AudioUnavailable("speech output needs the Python package pyttsx3 (pip install pyttsx3).") from None
        try:
            self._engine = pyttsx3.init()
        except Exception as exc:  # missing libespeak-ng raises OSError/RuntimeError deep inside
            raise AudioUnavailable(f"pyttsx3 could not start a speech engine ({' '.join(str(exc).split())}); "
                                   "install espeak-ng.") from None
        self._lock = threading.Lock()
        self._configure()

    def _configure(self) -> None:
        engine = self._engine
        engine.setProperty("rate", self.spec.rate_wpm)
        voice = self.spec.voice
        try:
            ids = {v.id.lower(): v.id for v in engine.getProperty("voices")}
            base, _, variant = voice.partition("+")
            for cand in (base, f"gmw/{base}"):
                if cand.lower() in ids:
                    engine.setProperty("voice", ids[cand.lower()] + (f"+{variant}" if variant else ""))
                    break
            else:
                engine.setProperty("voice", voice)
        except Exception:  # voice lists differ between drivers; keep the default voice
            pass

    def synthesize(self, text: str) -> Clip:
        with self._lock, tempfile.TemporaryDirectory(prefix="teachbot-tts-") as tmp:
            path = Path(tmp) / "say.wav"
            self.to_wav(text, path, _locked=True)
            return read_wav(path)

    def to_wav(self, text: str, path: str | Path, *, _locked: bool = False) -> Path:
        if not _locked:
            with self._lock:
                return self.to_wav(text, path, _locked=True)
        engine = self._engine
        self._configure()
        for _attempt in range(3):  # the espeak driver now and then ends its loop before synthesizing
            real_stdout = sys.stdout
            sys.stdout = _DropSavedNotice(real_stdout)
            try:
                engine.save_to_file(text, str(path))
                engine.runAndWait()
            finally:
                sys.stdout = real_stdout
                driver = getattr(getattr(engine, "proxy", None), "_driver", None)
                if driver is not None and hasattr(driver, "_save_file"):
                    driver._save_file = None  # otherwise the next say() would write into this file
            if Path(path).exists() and Path(path).stat().st_size > 44:
                return Path(path)
        raise AudioError("pyttsx3 produced no audio.")


def default_synthesizer(spec: VoiceSpec | None = None) -> Synthesizer:
    """pyttsx3 if it works, else the espeak-ng program; ``AudioUnavailable`` if neither does."""
    reasons = []
    for cls in (Pyttsx3Synthesizer, EspeakSynthesizer):
        try:
            return cls(spec)
        except AudioUnavailable as exc:
            reasons.append(str(exc))
    raise AudioUnavailable(reasons[-1])


# -- output --------------------------------------------------------------------------------------

class AudioOutput(Protocol):
    def play(self, clip: Clip, stop: threading.Event) -> None:
        """Play to the end or until ``stop`` is set."""
        ...


class SoundDeviceOutput:
    """The default output device through sounddevice."""

    def __init__(self, device: int | str | None = None) -> None:
        self.device = device
        try:
            import sounddevice as sd
        except ImportError:
            raise AudioUnavailable("speech output needs the Python package sounddevice.") from None
        except OSError:
            raise AudioUnavailable("speech output needs the PortAudio library (apt-get install libportaudio2).") \
                from None
        try:
            sd.check_output_settings(device=device, channels=1, dtype="int16", samplerate=22050)
        except Exception as exc:
            raise AudioUnavailable(f"no audio output device ({' '.join(str(exc).split())}).") from None
        self._sd = sd

    def play(self, clip: Clip, stop: threading.Event) -> None:
        sd = self._sd
        done = threading.Event()
        position = 0
        data = clip.samples

        def callback(outdata, frames, time_info, status) -> None:
            nonlocal position
            chunk = data[position:position + frames]
            outdata[: len(chunk), 0] = chunk
            outdata[len(chunk):, 0] = 0
            position += frames
            if position >= len(data):
                raise sd.CallbackStop

        with sd.OutputStream(samplerate=clip.rate, channels=1, dtype="int16", device=self.device,
                             callback=callback, finished_callback=done.set):
            while not done.wait(0.02):
                if stop.is_set():
                    break


class NullOutput:
    """Plays nothing but takes the clip's duration (tests of the speaking state; machines without sound)."""

    def play(self, clip: Clip, stop: threading.Event) -> None:
        stop.wait(clip.seconds)


# -- speakers ------------------------------------------------------------------------------------

class SilentSpeaker:
    """Speaks nothing (the caller has printed the line); ``reason`` says why there is no voice."""

    def __init__(self, reason: str = "") -> None:
        self.reason = reason

    @property
    def is_speaking(self) -> bool:
        return False

    def speak(self, text: str) -> None:
        return None

    def stop(self) -> None:
        return None

    def wait(self, timeout: float | None = None) -> bool:
        return True


class AudioSpeaker:
    """Synthesizes each line and plays it in a background thread; ``stop`` cuts it off.

    Lines spoken while one is playing are queued behind it; ``stop`` also drops
    the queue.
    """

    def __init__(self, synthesizer: Synthesizer, output: AudioOutput) -> None:
        self.synthesizer = synthesizer
        self.output = output
        self._lines: list[str] = []
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._busy = False
        self._closed = False
        self.errors: list[str] = []
        self._thread = threading.Thread(target=self._run, name="teachbot-speaker", daemon=True)
        self._thread.start()

    @property
    def is_speaking(self) -> bool:
        with self._cond:
            return self._busy or bool(self._lines)

    def speak(self, text: str) -> None:
        if not text.strip():
            return
        with self._cond:
            self._lines.append(text)
            self._cond.notify_all()

    def stop(self) -> None:
        with self._cond:
            self._lines.clear()
            if self._busy:
                self._stop.set()

    def wait(self, timeout: float | None = None) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: not self._busy and not self._lines, timeout)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._lines.clear()
            self._stop.set()
            self._cond.notify_all()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._lines or self._closed)
                if self._closed:
                    return
                text = self._lines.pop(0)
                self._busy = True
                self._stop.clear()
            try:
                clip = self.synthesizer.synthesize(text)
                if not self._stop.is_set():
                    self.output.play(clip, self._stop)
            except Exception as exc:  # a failing voice must not take the dialogue down
                self.errors.append(" ".join(str(exc).split()))
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()


def make_speaker(*, text_only: bool = False, spec: VoiceSpec | None = None,
                 device: int | str | None = None) -> tuple[AudioSpeaker | SilentSpeaker, str | None]:
    """The best speaker this machine allows, and a one-line note when it is silent (``None`` otherwise)."""
    if text_only:
        return SilentSpeaker("text only"), None
    try:
        synthesizer = default_synthesizer(spec)
        output = SoundDeviceOutput(device)
    except AudioUnavailable as exc:
        note = f"Replies are printed only: {exc}"
        return SilentSpeaker(note), note
    return AudioSpeaker(synthesizer, output), None


def synthesize_to_wav(text: str, path: str | Path, spec: VoiceSpec | None = None, *, engine: str = "espeak") -> Path:
    """Write ``text`` spoken by ``engine`` ("espeak" or "pyttsx3") to a WAV file (raw TTS, no noise)."""
    synth: Synthesizer = EspeakSynthesizer(spec) if engine == "espeak" else Pyttsx3Synthesizer(spec)
    clip = synth.synthesize(text)
    return write_wav(path, clip)
