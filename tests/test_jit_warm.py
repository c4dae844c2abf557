"""harness.jit_warm: the background compile fills numba's cache with the flight's kernels, and a
failed or absent one costs nothing but the wait."""

from __future__ import annotations

import pytest

from harness import jit_warm


def test_the_background_compile_fills_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    with jit_warm.start("flight") as warm:
        assert warm.wait()
    index = list(tmp_path.rglob("*.nbi"))
    assert index, "no numba cache index written"
    assert any(p.name.startswith(("compiled", "loop_kernel", "tick_kernel")) for p in index)


def test_no_process_is_a_warmup_that_did_not_finish():
    warm = jit_warm.Warmup(None)
    assert warm.wait() is False and warm.waited_s == 0.0


def test_unknown_kernels_are_refused():
    with pytest.raises(ValueError, match="unknown kernel set"):
        jit_warm.start("renderer")
