"""lipstim's disk cache (stimuli/cache.py) and the colour tables kept in it: the same arrays
to the bit, cached or not; a damaged or implausible entry is computed again; a process
whose tables are cached never imports colour-science."""

from __future__ import annotations

import hashlib
from importlib.metadata import version

import numpy as np
import pytest

from conftest import run_python
from stimuli.cache import cached_array
from stimuli.encode import colour

pytestmark = pytest.mark.render  # the subprocess below imports the renderer's modules


def test_cached_array_reads_checks_and_never_leaves_a_partial_file(tmp_path, monkeypatch):
    monkeypatch.setenv("LIPSTIM_CACHE", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return np.arange(5, dtype=np.float32)

    def valid(a):
        return a.shape == (5,)

    first = cached_array("kind", "key", compute, valid)
    assert calls == [1] and (tmp_path / "kind" / "key.npy").is_file()
    again = cached_array("kind", "key", compute, valid)
    assert calls == [1] and np.array_equal(again, first) and again.dtype == np.float32
    (tmp_path / "kind" / "key.npy").write_bytes(b"\x93NUMPY broken")  # damaged: computed again
    assert np.array_equal(cached_array("kind", "key", compute, valid), first) and len(calls) == 2
    np.save(tmp_path / "kind" / "key.npy", np.zeros(3))  # rejected by valid: computed again
    assert np.array_equal(cached_array("kind", "key", compute, valid), first) and len(calls) == 3
    assert np.load(tmp_path / "kind" / "key.npy").shape == (5,)  # and replaced
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setenv("LIPSTIM_CACHE", str(blocked))  # the cache cannot be made: still works
    assert np.array_equal(cached_array("kind", "key", compute, valid), first)
    assert sorted(p.name for p in (tmp_path / "kind").iterdir()) == ["key.npy"]  # no *.tmp


def test_colour_tables_come_from_the_cache_bit_for_bit(tmp_path, monkeypatch):
    monkeypatch.setenv("LIPSTIM_CACHE", str(tmp_path))
    for f in (colour.transfer_table, colour.inverse_table):
        f.cache_clear()
    try:
        fresh = {
            "transfer-srgb-4096": colour.transfer_table("srgb").copy(),
            "transfer-bt709-4096": colour.transfer_table("bt709").copy(),
            "inverse-bt709-256": colour.inverse_table("bt709").copy(),
        }
        ver = version("colour-science")
        for key, table in fresh.items():
            path = tmp_path / "colour" / f"{key}-{colour.TABLE_SCHEME}-colour-science-{ver}.npy"
            assert np.load(path).tobytes() == table.tobytes(), key
        # An implausible table (decreasing) is not used: computed again, the same bits.
        path = (
            tmp_path
            / "colour"
            / f"transfer-srgb-4096-{colour.TABLE_SCHEME}-colour-science-{ver}.npy"
        )
        np.save(path, fresh["transfer-srgb-4096"][::-1].copy())
        colour.transfer_table.cache_clear()
        assert colour.transfer_table("srgb").tobytes() == fresh["transfer-srgb-4096"].tobytes()
        assert not colour.transfer_table("srgb").flags.writeable
    finally:
        for f in (colour.transfer_table, colour.inverse_table):
            f.cache_clear()
    # A new process with these tables cached builds the video output without colour-science.
    p = run_python(
        "import hashlib, sys\n"
        "from stimuli.designs.pipeline.outputs import coded_output as output\n"
        "o = output('video', 'bt709', 'uint8')\n"
        "print('colour' in sys.modules, 'matplotlib' in sys.modules,"
        " hashlib.sha256(o.table.tobytes()).hexdigest())\n",
        env={"LIPSTIM_CACHE": str(tmp_path)},
    )
    assert p.returncode == 0, p.stderr
    digest = hashlib.sha256(fresh["transfer-bt709-4096"].tobytes()).hexdigest()
    assert p.stdout.split() == ["False", "False", digest]
