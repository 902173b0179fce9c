"""Bounded reading of input files: a FIFO, a device, a folder, an over-size file, deep
nesting and over-long numbers are one-line errors naming the file, never a hang, an
out-of-memory or a traceback (each command run in a fresh process with a time bound)."""

from __future__ import annotations

import os

import pytest

from conftest import assert_one_line_error, run_lipstim
from visemes.errors import LipstimError
from visemes.inputfiles import LIMITS, MIB, parse_guard, read_input


def test_read_input_refuses_what_is_not_a_bounded_regular_file(tmp_path):
    ok = tmp_path / "ok.toml"
    ok.write_bytes(b"a = 1\n")
    assert read_input(ok, "table") == b"a = 1\n"
    fifo = tmp_path / "pipe.TextGrid"
    os.mkfifo(fifo)
    for path, message in ((fifo, "is a FIFO, socket or device, not a file"),
                          ("/dev/zero", "is a FIFO, socket or device, not a file"),
                          (tmp_path, "is a folder, not a file"),
                          (tmp_path / "none.toml", r"cannot read \(No such file or directory\)")):  # fmt: skip
        with pytest.raises(LipstimError, match=message):
            read_input(path, "textgrid")
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(LIMITS["table"] + 1)  # sparse: no disk used
    with pytest.raises(LipstimError, match=r"big.toml: 8.0 MiB is more than a table file may be "
                                           r"\(8 MiB, docs/limits.md\)"):  # fmt: skip
        read_input(big, "table")
    assert LIMITS["table"] == 8 * MIB


def test_parse_guard_names_the_file():
    import json
    import tomllib

    with pytest.raises(LipstimError, match="x.toml: not valid TOML: nested too deeply"):
        with parse_guard("x.toml", "TOML"):
            tomllib.loads("a = " + "[" * 100000 + "]" * 100000)
    with pytest.raises(LipstimError, match="x.json: not valid JSON: a number with too many"):
        with parse_guard("x.json", "JSON"):
            json.loads("1" * 10000)
    with pytest.raises(ValueError, match="other"):  # any other ValueError is not its business
        with parse_guard("x", "JSON"):
            raise ValueError("other")


def test_commands_refuse_fifos_devices_and_huge_or_deep_files(tmp_path):
    fifo = tmp_path / "pipe.TextGrid"
    os.mkfifo(fifo)
    out = tmp_path / "out"
    cases = [
        (["say", "--textgrid", fifo, "-o", out / "a.mp4"], [str(fifo), "FIFO"]),
        (["say", "a/b/a", "--face", "/dev/zero", "-o", out / "b.mp4"], ["/dev/zero", "device"]),
        (["render", "/dev/zero", "-o", out / "c.mp4"], ["/dev/zero"]),
        (["check-rig", "/dev/zero"], ["/dev/zero"]),
    ]
    deep = tmp_path / "deep.toml"
    deep.write_text('[meta]\nkind = "lipstim-talker"\n[talker]\nage = ' + "[" * 50000 + "]" * 50000)
    cases.append((["say", "a/b/a", "--face", deep, "-o", out / "d.mp4"],
                  [str(deep), "nested too deeply"]))  # fmt: skip
    digits = tmp_path / "digits.toml"
    digits.write_text('[meta]\nkind = "lipstim-talker"\n[talker]\nage = 1' + "0" * 5000 + "\n")
    cases.append((["say", "a/b/a", "--face", digits, "-o", out / "e.mp4"],
                  [str(digits), "too many digits"]))  # fmt: skip
    big = tmp_path / "big.tracks.csv"
    with open(big, "wb") as f:
        f.truncate(LIMITS["tracks"] + 1)
    cases.append((["render", big, "-o", out / "f.mp4"], [str(big), "512 MiB"]))
    for args, needles in cases:
        proc = run_lipstim(*args, timeout=60)
        if args[0] == "check-rig":
            assert proc.returncode == 1 and "/dev/zero" in proc.stdout + proc.stderr, proc
            assert "Traceback" not in proc.stderr
            continue
        assert_one_line_error(proc, *needles)
    assert not out.exists() or not any(out.rglob("*.mp4"))
