"""The clip's sound in the studio: the types it serves, and a WAV's peaks for the timeline.

:func:`wav_peaks` reads a WAV with the standard library's ``wave`` module (8-bit unsigned;
16, 24, 32-bit signed PCM) into min/max peaks per span of time, every channel together.
"""

from __future__ import annotations

import wave
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import StudioError

__all__ = ["AUDIO_TYPES", "wav_peaks"]

#: The sound files the studio serves, by suffix, with their media types.
AUDIO_TYPES = {".wav": "audio/wav", ".mp3": "audio/mpeg", ".ogg": "audio/ogg",
               ".oga": "audio/ogg", ".opus": "audio/ogg", ".flac": "audio/flac",
               ".m4a": "audio/mp4", ".aac": "audio/aac", ".webm": "audio/webm"}


def wav_peaks(path: Path, bins: int) -> dict[str, Any]:
    """Min/max peaks of the WAV at ``path`` in ``bins`` equal spans of time.

    Returns:
        ``{duration_s, peaks: [[min, max] per bin]}``, samples scaled to [-1, 1], every
        channel together; a StudioError (415) for a file that is not PCM WAV.
    """
    if path.suffix.lower() != ".wav":
        raise StudioError(f"audio {path.name}: peaks are read from WAV files only (the "
                          f"standard library's wave module); convert it to .wav", 415)
    try:
        with wave.open(str(path), "rb") as w:
            width, channels, rate = w.getsampwidth(), w.getnchannels(), w.getframerate()
            frames = w.readframes(w.getnframes())
    except (wave.Error, EOFError, OSError) as e:
        raise StudioError(f"audio {path.name}: cannot read the WAV: {e}", 415) from None
    samples = _pcm(frames, width).reshape(-1, channels) if frames else np.zeros((0, 1))
    n = samples.shape[0]
    duration = n / rate if rate else 0.0
    edges = np.linspace(0, n, bins + 1).astype(int)
    peaks = []
    lo, hi = samples.min(axis=1) if n else samples, samples.max(axis=1) if n else samples
    for a, b in zip(edges[:-1], edges[1:]):
        if b > a:
            peaks.append([round(float(lo[a:b].min()), 4), round(float(hi[a:b].max()), 4)])
        else:
            peaks.append([0.0, 0.0])
    return {"duration_s": duration, "peaks": peaks}


def _pcm(frames: bytes, width: int) -> np.ndarray:
    """PCM bytes as floats in [-1, 1] (8-bit unsigned; 16, 24, 32-bit signed)."""
    if width == 1:
        return (np.frombuffer(frames, dtype=np.uint8).astype(float) - 128.0) / 128.0
    if width == 2:
        return np.frombuffer(frames, dtype="<i2").astype(float) / 32768.0
    if width == 3:
        b = np.frombuffer(frames, dtype=np.uint8).reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        v = np.where(v >= 1 << 23, v - (1 << 24), v)
        return v.astype(float) / float(1 << 23)
    if width == 4:
        return np.frombuffer(frames, dtype="<i4").astype(float) / float(1 << 31)
    raise StudioError(f"audio: {8 * width}-bit samples are not PCM the studio reads", 415)
