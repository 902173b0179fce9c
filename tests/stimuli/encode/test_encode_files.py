"""Writing files on a full disk: one OSError naming the file, and no partial file left (WAV and
the atomic writer); a WAV round-trips."""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest

from stimuli.encode.audio import read_wav, write_wav


@pytest.fixture
def tiny_disk(tmp_path):
    """A 16 KiB tmpfs (needs root, as on CI's fresh machine; skipped otherwise)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    where = tmp_path / "tiny"
    where.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(where)],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    yield where
    subprocess.run(["umount", str(where)], check=False)


def test_a_wav_round_trips(tmp_path):
    samples = (np.sin(np.arange(2205) / 5.0) * 8000).astype(np.int16)
    path = write_wav(tmp_path / "x.wav", samples, 22050)
    got = read_wav(path)
    assert got.rate == 22050 and np.array_equal(got.samples, samples)


def test_a_full_disk_names_the_file_and_leaves_nothing(tiny_disk):
    path = tiny_disk / "x.wav"
    with pytest.raises(OSError) as err:
        write_wav(path, np.zeros(100_000, np.int16), 22050)
    assert err.value.filename == str(path) and "No space left" in err.value.strerror
    assert not path.exists()


def test_write_atomic_on_a_full_disk_names_the_file_and_leaves_nothing(tiny_disk):
    from stimuli.encode.files import write_atomic

    path = tiny_disk / "x.mp4"
    with pytest.raises(OSError) as err:
        write_atomic(path, b"\0" * 100_000)
    assert err.value.filename == str(path) and "No space left" in err.value.strerror
    assert list(tiny_disk.iterdir()) == []
