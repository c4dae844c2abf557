"""No silent overwrite, and no half-written file under a final name."""

from __future__ import annotations

import numpy as np
import pytest

from contract.atomic import atomic_path, save_json, save_npz
from harness.run_folder import RunDirError, RunFolder


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "flight.npz"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("interrupted")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_replaces_only_when_complete(tmp_path):
    target = tmp_path / "metrics.json"
    save_json(target, {"a": 1})
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text('{"a": 2')
        raise KeyboardInterrupt
    assert target.read_text().strip().replace(" ", "").replace("\n", "") == '{"a":1}'
    save_npz(tmp_path / "x.npz", x=np.arange(3))
    assert np.load(tmp_path / "x.npz")["x"].tolist() == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json", "x.npz"]


def test_claim_dir_refuses_an_earlier_run(tmp_path):
    out = tmp_path / "run"
    RunFolder.claim(out, ["plan.npz"], whole=True)
    (out / "plan.npz").write_text("earlier")
    with pytest.raises(RunDirError, match="earlier run"):
        RunFolder.claim(out, ["plan.npz"], whole=True)
    with pytest.raises(RunDirError, match=r"plan\.npz"):
        RunFolder.claim(out, ["plan.npz"], whole=False)
    assert RunFolder.claim(out, ["flight.npz"], whole=False).path == out  # adding files is fine
    assert (out / "plan.npz").read_text() == "earlier"
    (tmp_path / "file").write_text("x")
    with pytest.raises(RunDirError, match="not a folder"):
        RunFolder.claim(tmp_path / "file", [], whole=True)


def test_fresh_run_dirs_never_collide(tmp_path):
    a = RunFolder.fresh("simple", tmp_path).path
    b = RunFolder.fresh("simple", tmp_path).path
    assert a != b and a.is_dir() and b.is_dir()
    assert a.name.startswith("simple-") and b.parent == tmp_path
