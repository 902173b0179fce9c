"""espeak-ng through libespeak-ng (ctypes): letter-to-sound, and speech audio with per-phoneme
times from the synthesiser's own phoneme events.  The only module that touches libespeak-ng.

API used (``speak_lib.h``, espeak-ng 1.51, API revision 12)::

    int  espeak_Initialize(espeak_AUDIO_OUTPUT output, int buflength, const char *path,
                           int options);          // AUDIO_OUTPUT_SYNCHRONOUS = 2
    void espeak_SetSynthCallback(int (*cb)(short *wav, int n, espeak_EVENT *events));
    int  espeak_SetVoiceByName(const char *name);
    int  espeak_SetParameter(espeak_PARAMETER p, int value, int relative);  // espeakRATE = 1
    int  espeak_Synth(const void *text, size_t size, unsigned position, int position_type,
                      unsigned end_position, unsigned flags, unsigned *uid, void *user_data);
    const char *espeak_TextToPhonemes(const void **textptr, int textmode, int phonememode);

    typedef struct { int type; unsigned unique_identifier; int text_position; int length;
                     int audio_position; /* ms */ int sample; void *user_data;
                     union { int number; const char *name; char string[8]; } id;
                   } espeak_EVENT;

With ``espeakINITIALIZE_PHONEME_EVENTS`` (0x0001) every phoneme produces an
``espeakEVENT_PHONEME`` (7) event whose ``id.string`` is the phoneme's mnemonic.  Its
``audio_position`` is in whole milliseconds; its ``sample`` field is the exact sample index
(espeak-ng computes ``audio_position = 1000 * sample / rate``, see ``MarkerEvent`` in
``speech.c``).  lipstim uses ``sample`` and checks it against ``audio_position``.

Synthesis says exactly the phonemes it is given (``[[...]]`` phoneme input, see
:func:`visemes.espeak_phonemes.espeak_input`), so the segments are the requested phonemes
with espeak-ng's times (:func:`visemes.espeak_phonemes.align`).  The audio gets the default
model's lead-in and lead-out silence (``durations.toml``) as zero samples, so every timing
source starts and ends the same way.

MBROLA voices (``mb-us1``, ``mb-us2``, ``mb-us3`` ...) are used when the ``mbrola`` program and
the voice data are installed; they are not free software (Debian contrib/non-free) and are an
explicit opt-in (``docs/inputs.md``, "MBROLA").  Asking for one that is not installed is an error
that says what to install.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import shutil
import threading
import wave
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from visemes.errors import LipstimError
from visemes.espeak_phonemes import (
    Unit,
    align,
    espeak_input,
    events_to_units,
    mnemonics_to_phonemes,
)
from visemes.segments import SILENCE, Phone, Segment

AUDIO_OUTPUT_SYNCHRONOUS = 2
INITIALIZE_PHONEME_EVENTS = 0x0001
INITIALIZE_DONT_EXIT = 0x8000
EVENT_LIST_TERMINATED = 0
EVENT_PHONEME = 7
EVENT_SAMPLERATE = 8
POS_CHARACTER = 1
CHARS_UTF8 = 1
PHONEMES_INPUT = 0x100
PARAM_RATE = 1
PARAM_WORDGAP = 7
RATE_NORMAL_WPM = 175
RATE_MIN_WPM, RATE_MAX_WPM = 80, 450
DEFAULT_VOICE = "en-us"
RANDOM_SEED = 1  # glibc's rand() starts from seed 1
MBROLA_DIRS = ("/usr/share/mbrola/{v}", "/usr/share/mbrola/{v}/{v}", "/usr/share/mbrola/voices/{v}")


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_int),
        ("unique_identifier", ctypes.c_uint),
        ("text_position", ctypes.c_int),
        ("length", ctypes.c_int),
        ("audio_position", ctypes.c_int),
        ("sample", ctypes.c_int),
        ("user_data", ctypes.c_void_p),
        ("id", _EventId),
    ]


_CALLBACK = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event)
)


@dataclass
class _Engine:
    """The initialised library (one per process: espeak-ng keeps global state).

    ``seed`` resets espeak-ng's random generator (its noise sources) before each synthesis, so
    the same input gives the same samples however many syntheses came before: espeak-ng 1.51
    draws from the C library's ``rand()`` (``srand``), 1.52 and later from its own generator
    (``espeak_ng_SetRandSeed``).
    """

    lib: ctypes.CDLL
    sample_rate: int
    seed: object
    lock: threading.Lock = field(default_factory=threading.Lock)


@lru_cache(maxsize=1)
def _engine() -> _Engine:
    name = ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError:
        raise LipstimError(
            "libespeak-ng is not installed; install it with 'apt-get install libespeak-ng1 "
            "espeak-ng' (or use --timing default and --g2p cmudict)"
        ) from None
    lib.espeak_Initialize.restype = ctypes.c_int
    lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
    lib.espeak_SetSynthCallback.restype = None
    lib.espeak_SetSynthCallback.argtypes = [_CALLBACK]
    lib.espeak_SetVoiceByName.restype = ctypes.c_int
    lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
    lib.espeak_SetParameter.restype = ctypes.c_int
    lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.espeak_Synth.restype = ctypes.c_int
    lib.espeak_Synth.argtypes = [
        ctypes.c_void_p,
        ctypes.c_size_t,
        ctypes.c_uint,
        ctypes.c_int,
        ctypes.c_uint,
        ctypes.c_uint,
        ctypes.POINTER(ctypes.c_uint),
        ctypes.c_void_p,
    ]
    lib.espeak_TextToPhonemes.restype = ctypes.c_char_p
    lib.espeak_TextToPhonemes.argtypes = [
        ctypes.POINTER(ctypes.c_char_p),
        ctypes.c_int,
        ctypes.c_int,
    ]
    lib.espeak_Info.restype = ctypes.c_char_p
    lib.espeak_Info.argtypes = [ctypes.c_void_p]
    rate = lib.espeak_Initialize(
        AUDIO_OUTPUT_SYNCHRONOUS, 0, None, INITIALIZE_PHONEME_EVENTS | INITIALIZE_DONT_EXIT
    )
    if rate <= 0:
        raise LipstimError(
            "libespeak-ng could not start (its data folder espeak-ng-data is missing?); "
            "reinstall with 'apt-get install --reinstall libespeak-ng1 espeak-ng-data'"
        )
    try:
        seed = lib.espeak_ng_SetRandSeed
        seed.argtypes, seed.restype = [ctypes.c_long], None
    except AttributeError:  # espeak-ng <= 1.51 uses the C library's rand()
        seed = ctypes.CDLL(None).srand
        seed.argtypes, seed.restype = [ctypes.c_uint], None
    return _Engine(lib, rate, seed)


def espeak_version() -> str:
    """The libespeak-ng version string (``"1.51"``)."""
    return _engine().lib.espeak_Info(None).decode()


def mbrola_voice_paths(voice: str) -> tuple[str | None, list[Path]]:
    """For an MBROLA voice name (``mb-us1``): the ``mbrola`` program's path (or None) and the
    places where its voice data may be (existing ones first)."""
    database = voice.split("/")[-1].removeprefix("mb-").split("-")[0]
    paths = [Path(p.format(v=database)) for p in MBROLA_DIRS]
    return shutil.which("mbrola"), sorted(paths, key=lambda p: not p.is_file())


def check_mbrola(voice: str) -> None:
    """A clear error when an MBROLA voice is asked for but MBROLA or the voice is missing."""
    program, paths = mbrola_voice_paths(voice)
    have_voice = paths[0].is_file()
    if program is not None and have_voice:
        return
    missing = [] if program else ["the mbrola program"]
    if not have_voice:
        missing.append(f"its voice data ({MBROLA_DIRS[1].format(v=paths[0].name)})")
    raise LipstimError(
        f"MBROLA voice '{voice}' needs {' and '.join(missing)}, which are not installed; "
        "MBROLA is not free software and is an explicit opt-in: enable Debian's contrib and "
        f"non-free sections, then 'apt-get install mbrola mbrola-{paths[0].name}' "
        "(docs/inputs.md, MBROLA), or use the default voice en-us"
    )


def _select_voice(engine: _Engine, voice: str) -> None:
    if voice.split("/")[-1].startswith("mb-"):
        check_mbrola(voice)
    if engine.lib.espeak_SetVoiceByName(voice.encode()) != 0:
        raise LipstimError(
            f"espeak-ng has no voice '{voice}'; list the English ones with "
            "'espeak-ng --voices=en' (default: en-us)"
        )


def text_to_mnemonics(word: str, voice: str = DEFAULT_VOICE) -> str:
    """espeak-ng's letter-to-sound rules for ``word``: its mnemonics separated by spaces, with
    stress marks (``"spiːtʃ"`` -> ``"s p 'i: tS"``)."""
    engine = _engine()
    with engine.lock:
        _select_voice(engine, voice)
        buf = ctypes.create_string_buffer(word.encode("utf-8"))
        ptr = ctypes.c_char_p(ctypes.addressof(buf))
        parts = []
        separator = ord(" ") << 8
        while ptr.value:
            result = engine.lib.espeak_TextToPhonemes(ctypes.byref(ptr), CHARS_UTF8, separator)
            if result:
                parts.append(result.decode("utf-8"))
    return " ".join(parts)


def g2p_word(word: str, voice: str = DEFAULT_VOICE) -> list[tuple[str, int | None]]:
    """``word`` -> ARPAbet through espeak-ng's letter-to-sound rules (``--g2p espeak``)."""
    return mnemonics_to_phonemes(
        text_to_mnemonics(word, voice), where=f"word '{word}' (espeak-ng {voice}): "
    )


@dataclass(frozen=True)
class Synthesis:
    """Speech from espeak-ng and its timing.

    Attributes
    ----------
    segments : list of Segment
        Contiguous from 0 to the audio's end (seconds).
    audio : numpy.ndarray
        int16, mono, shape ``(n_samples,)``.
    sample_rate : int
        Hz (22050 for espeak-ng's own voices, 16000 for most MBROLA voices).
    """

    segments: list
    audio: object
    sample_rate: int

    @property
    def duration(self) -> float:
        """Audio length in seconds."""
        return len(self.audio) / self.sample_rate

    def __iter__(self):
        """``segments, audio, sample_rate = synthesize(...)``."""
        return iter((self.segments, self.audio, self.sample_rate))


def synthesize(
    phones: list[Phone],
    rate: float = 1.0,
    voice: str = DEFAULT_VOICE,
    lead_in: float = 0.0,
    lead_out: float = 0.0,
) -> Synthesis:
    """Say ``phones`` with espeak-ng; return the audio and the per-phoneme segments.

    Parameters
    ----------
    phones : list of Phone
        What to say (pauses included), e.g. from :func:`visemes.parse.phones_from_input`.
    rate : float
        Speaking-rate factor: espeak-ng's rate is ``175 * rate`` words per minute, which must be
        within its 80..450 (rate 0.46..2.57).
    voice : str
        espeak-ng voice name (``en-us``; MBROLA: ``mb-us1`` ...).
    lead_in, lead_out : float
        Seconds of silence (zero samples) added before and after the speech.

    Returns
    -------
    Synthesis
        The segments' summed duration equals the audio length (to the sample).
    """
    import numpy as np

    wpm = round(RATE_NORMAL_WPM * rate)
    if not RATE_MIN_WPM <= wpm <= RATE_MAX_WPM:
        raise LipstimError(
            f"speaking rate {rate:g} is {wpm} words per minute, outside espeak-ng's "
            f"{RATE_MIN_WPM}..{RATE_MAX_WPM} (rate 0.46..2.57)"
        )
    speech = [p for p in phones if p.symbol != SILENCE]
    if not speech:
        raise LipstimError("nothing to say: the input has no phonemes")
    text = espeak_input(phones)
    if voice.split("/")[-1].startswith("mb-"):
        check_mbrola(voice)
    pcm, events, sample_rate = _synthesize_in_fresh_process(text, wpm, voice)
    audio = np.frombuffer(pcm, dtype="<i2").astype(np.int16)
    if len(audio) == 0:
        raise LipstimError(f"espeak-ng produced no audio for: {text}")
    for name, sample, ms in events:
        if abs(1000.0 * sample / sample_rate - ms) > 1.0:
            raise LipstimError(
                f"espeak-ng event for '{name}' is inconsistent (sample {sample} vs {ms} ms at "
                f"{sample_rate} Hz); this libespeak-ng is not supported"
            )
    pad_a, pad_b = round(lead_in * sample_rate), round(lead_out * sample_rate)
    units = events_to_units([(name, s) for name, s, _ in events], len(audio))
    for u in units:
        u.start += pad_a
        u.end += pad_a
    if pad_a:
        if units[0].symbol == SILENCE:
            units[0].start = 0
        else:
            units.insert(0, Unit(SILENCE, 0, pad_a))
    if pad_b:
        if units[-1].symbol == SILENCE:
            units[-1].end += pad_b
        else:
            units.append(Unit(SILENCE, units[-1].end, units[-1].end + pad_b))
    audio = np.concatenate([np.zeros(pad_a, np.int16), audio, np.zeros(pad_b, np.int16)])
    timed = align(phones, units)
    segments = [
        Segment(
            ph.symbol,
            start / sample_rate,
            end / sample_rate,
            ph.stress if ph.symbol != SILENCE else None,
            ph.word,
        )
        for ph, start, end in timed
    ]
    return Synthesis(segments, audio, sample_rate)


def _synthesize_here(text: str, wpm: int, voice: str) -> tuple[bytes, list, int]:
    """Synthesise in this process: raw little-endian int16 samples, the phoneme events
    ``[(mnemonic, sample, ms), ...]`` and the sample rate.  Run once per process (see
    :func:`_synthesize_in_fresh_process`)."""
    engine = _engine()
    chunks: list[bytes] = []
    events: list[tuple[str, int, int]] = []
    rates: list[int] = []
    failures: list[BaseException] = []

    def callback(wav, n, event_ptr):
        try:
            if wav and n > 0:
                chunks.append(ctypes.string_at(wav, 2 * n))
            k = 0
            while event_ptr[k].type != EVENT_LIST_TERMINATED:
                ev = event_ptr[k]
                if ev.type == EVENT_PHONEME:
                    events.append((ev.id.string.decode("utf-8"), ev.sample, ev.audio_position))
                elif ev.type == EVENT_SAMPLERATE:
                    rates.append(ev.id.number)
                k += 1
        except BaseException as exc:  # never let an exception cross into C
            failures.append(exc)
            return 1
        return 0

    c_callback = _CALLBACK(callback)
    data = text.encode("utf-8")
    with engine.lock:
        _select_voice(engine, voice)
        engine.lib.espeak_SetSynthCallback(c_callback)
        engine.lib.espeak_SetParameter(PARAM_RATE, wpm, 0)
        engine.lib.espeak_SetParameter(PARAM_WORDGAP, 0, 0)
        engine.seed(RANDOM_SEED)
        status = engine.lib.espeak_Synth(
            data, len(data) + 1, 0, POS_CHARACTER, 0, CHARS_UTF8 | PHONEMES_INPUT, None, None
        )
    if failures:
        raise failures[0]
    if status != 0:
        raise LipstimError(f"espeak-ng failed to synthesise (error {status}) for: {text}")
    return b"".join(chunks), events, rates[-1] if rates else engine.sample_rate


def _synthesize_in_fresh_process(text: str, wpm: int, voice: str) -> tuple[bytes, list, int]:
    """:func:`_synthesize_here` in a new Python process.

    libespeak-ng keeps wave-generator state from one synthesis to the next (its pitch
    "flutter" phase, among others; neither ``espeak_Cancel`` nor ``espeak_Terminate`` +
    ``espeak_Initialize`` resets it), so in one process the same input gives different samples
    depending on what was said before (measured: up to 9 samples' difference in length, and
    different waveforms from sample 64 on).  The first synthesis of a process is reproducible,
    so every synthesis runs as the first of its own process (about 0.1 s each).
    """
    import json
    import subprocess
    import sys

    root = str(Path(__file__).resolve().parents[1])
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    request = json.dumps({"text": text, "wpm": wpm, "voice": voice}).encode()
    proc = subprocess.run(
        [sys.executable, "-m", "visemes.espeak"],
        input=request,
        capture_output=True,
        env=env,
        timeout=600,
    )
    header, _, pcm = proc.stdout.partition(b"\n")
    try:
        reply = json.loads(header)
    except ValueError:
        tail = proc.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no output"]
        raise LipstimError(f"the espeak-ng worker process failed: {tail[0]}") from None
    if "error" in reply:
        raise LipstimError(reply["error"])
    if len(pcm) != reply["bytes"]:
        raise LipstimError("the espeak-ng worker process returned truncated audio")
    return pcm, [tuple(e) for e in reply["events"]], int(reply["sample_rate"])


def _worker_main() -> None:
    """``python -m visemes.espeak``: one synthesis, request as JSON on stdin; replies with a
    JSON line (events, sample rate, byte count, or error) followed by the raw samples."""
    import json
    import sys

    request = json.loads(sys.stdin.buffer.read())
    try:
        pcm, events, rate = _synthesize_here(request["text"], request["wpm"], request["voice"])
    except LipstimError as exc:
        sys.stdout.buffer.write(json.dumps({"error": str(exc)}).encode() + b"\n")
        return
    reply = {"events": events, "sample_rate": rate, "bytes": len(pcm)}
    sys.stdout.buffer.write(json.dumps(reply).encode() + b"\n" + pcm)


def write_wav(path: str | Path, audio, sample_rate: int) -> Path:
    """Write int16 mono ``audio`` as a WAV file (stdlib ``wave``), atomically."""
    import numpy as np

    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        with wave.open(str(tmp), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(int(sample_rate))
            w.writeframes(np.asarray(audio, dtype="<i2").tobytes())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


if __name__ == "__main__":
    _worker_main()
