"""The batch output folder: lock, finished markers, path safety, cleaning after a kill.

No rendering: files are written with made-up bytes.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time

import pytest

from conftest import ROOT
from stimuli.batch.folder import BatchFolder
from visemes.errors import LipstimError


def test_a_second_writer_is_refused_with_the_holders_pid(tmp_path):
    # The holder is another process, as with two real runs.
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from stimuli.batch.folder import BatchFolder\n"
            f"with BatchFolder({str(tmp_path)!r}).lock():\n"
            "    print('locked', flush=True); time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(LipstimError) as exc:
            with BatchFolder(tmp_path).lock():
                pass
        message = str(exc.value)
        assert (
            f"pid {holder.pid}" in message and str(tmp_path / ".lipstim-batch" / "lock") in message
        )
    finally:
        holder.kill()
        holder.wait()
    # the kernel released the lock when the holder died (SIGKILL): a new run may start
    with BatchFolder(tmp_path).lock():
        assert (tmp_path / ".lipstim-batch" / "lock").read_text().strip() == str(os.getpid())


def test_targets_stay_inside_the_folder(tmp_path):
    folder = BatchFolder(tmp_path / "out")
    (tmp_path / "out").mkdir()
    assert folder.target("a/b.mp4") == tmp_path / "out" / "a" / "b.mp4"
    for bad in ("/etc/passwd", "../x.mp4", "a/../../x", ".hidden/x", "a/.x", ""):
        with pytest.raises(LipstimError):
            folder.target(bad)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (tmp_path / "out" / "link").symlink_to(outside)
    with pytest.raises(LipstimError, match="symlink"):
        folder.target("link/x.mp4")
    (tmp_path / "out" / "f.mp4").symlink_to(outside / "f.mp4")
    with pytest.raises(LipstimError, match="symlink"):
        folder.target("f.mp4")
    # A deeper folder through the symlink is refused before anything is created out there.
    with pytest.raises(LipstimError, match="a symlink leads out of the output folder"):
        folder.target("link/new/deeper/x.mp4")
    (tmp_path / "out" / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(LipstimError, match="a symlink leads out of the output folder"):
        folder.target("dangling/x.mp4")
    assert list(outside.iterdir()) == [] and not (tmp_path / "nowhere").exists()


def test_clean_never_follows_a_symlinked_stimulus_folder_out(tmp_path):
    """A stimulus folder that is a symlink out of the output folder is not cleaned: the
    partial-looking file out there stays."""
    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    outside.mkdir()
    victim = outside / ".keep.mp4.partial-42"
    victim.write_bytes(b"not ours")
    (out / "v").symlink_to(outside)
    assert BatchFolder(out).clean({"v"}) == []
    assert victim.read_bytes() == b"not ours"


def test_finished_means_marker_with_same_hash_and_intact_files(tmp_path):
    folder = BatchFolder(tmp_path)
    files = {"aba.mp4": b"video", "aba.json": b"{}", "aba_frames/aba_00000.png": b"png"}
    written = folder.write_stimulus("aba", "sub/aba", "h1", files, {})
    assert written == {f"sub/{k}": hashlib.sha256(v).hexdigest() for k, v in files.items()}
    assert (tmp_path / "sub" / "aba_frames" / "aba_00000.png").read_bytes() == b"png"
    assert folder.finished("aba", "h1")
    assert not folder.finished("aba", "h2")  # inputs changed
    assert not folder.finished("ada", "h1")  # never rendered
    (tmp_path / "sub" / "aba.mp4").write_bytes(b"vide0")  # damaged
    assert not folder.finished("aba", "h1")
    (tmp_path / "sub" / "aba.mp4").unlink()  # missing
    assert not folder.finished("aba", "h1")
    # written again without frames: the old frames go, and it is finished again
    folder.write_stimulus("aba", "sub/aba", "h3", {"aba.mp4": b"v2", "aba.json": b"{}"}, {})
    assert folder.finished("aba", "h3")
    assert not (tmp_path / "sub" / "aba_frames" / "aba_00000.png").exists()


def test_the_marker_is_written_after_every_file(tmp_path, monkeypatch):
    import stimuli.batch.folder as folder_mod

    order = []
    real = folder_mod.write_atomic

    def spy(path, data):
        order.append(path.name)
        time.sleep(0.001)
        return real(path, data)

    monkeypatch.setattr(folder_mod, "write_atomic", spy)
    BatchFolder(tmp_path).write_stimulus(
        "aba", "aba", "h", {"aba.json": b"{}", "aba.mp4": b"v", "aba.tracks.csv": b"t"}, {}
    )
    assert order == ["aba.mp4", "aba.tracks.csv", "aba.json", "aba.json"]
    assert (tmp_path / ".lipstim-batch" / "done" / "aba.json").exists()


def test_clean_removes_only_what_a_killed_run_leaves(tmp_path):
    folder = BatchFolder(tmp_path)
    keep = [tmp_path / "aba.mp4", tmp_path / "v" / "ada.json", tmp_path / "v" / ".notes"]
    junk = [
        tmp_path / ".aba.mp4.partial-123",
        tmp_path / "v" / ".ada.json.partial-9",
        tmp_path / "v" / "ada_frames" / ".ada_00003.png.partial-77.png",
        tmp_path / ".lipstim-batch" / "done" / ".ada.json.partial-9",
        tmp_path / ".lipstim-batch" / "staging" / "ada.x" / "ada.mp4",
    ]
    for p in keep + junk:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"x")
    removed = folder.clean(["", "v"])
    assert all(p.exists() for p in keep)
    assert not any(p.exists() for p in junk)
    assert len(removed) == 4 and not (tmp_path / ".lipstim-batch" / "staging").exists()


def test_a_stimulus_s_files_appear_together_or_not_at_all(tmp_path, monkeypatch):
    """A sidecar path blocked by a folder is refused before any file is written; a write
    that fails part way (a full disk) removes the files already written, so no video is left
    looking finished without its sidecar."""
    folder = BatchFolder(tmp_path)
    files = {"aba.mp4": b"video", "aba.tracks.csv": b"t", "aba.json": b"{}"}
    (tmp_path / "aba.json").mkdir()
    with pytest.raises(LipstimError, match="aba.json: a folder is in the way"):
        folder.write_stimulus("aba", "aba", "h", files, {})
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == ["aba.json"]
    (tmp_path / "aba.json").rmdir()

    import stimuli.batch.folder as module

    real = module.write_atomic

    def full_disk(path, data):
        if path.name == "aba.json":
            raise OSError(28, "No space left on device", str(path))
        return real(path, data)

    monkeypatch.setattr(module, "write_atomic", full_disk)
    with pytest.raises(OSError, match="No space left"):
        folder.write_stimulus("aba", "aba", "h", files, {})
    assert [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")] == []
    assert not folder.finished("aba", "h")
