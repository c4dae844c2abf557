"""No silent overwrite, and no half-written file under a final name."""

from __future__ import annotations

import numpy as np
import pytest

from contract.atomic import atomic_path, save_json, save_npz
from harness.rundir import RunDirError, claim_dir, fresh_run_dir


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
    claim_dir(out, ["plan.npz"], must_be_empty=True)
    (out / "plan.npz").write_text("earlier")
    with pytest.raises(RunDirError, match="earlier run"):
        claim_dir(out, ["plan.npz"], must_be_empty=True)
    with pytest.raises(RunDirError, match=r"plan\.npz"):
        claim_dir(out, ["plan.npz"], must_be_empty=False)
    assert claim_dir(out, ["flight.npz"], must_be_empty=False) == out  # adding files is fine
    assert (out / "plan.npz").read_text() == "earlier"
    (tmp_path / "file").write_text("x")
    with pytest.raises(RunDirError, match="not a folder"):
        claim_dir(tmp_path / "file", [], must_be_empty=True)


def test_fresh_run_dirs_never_collide(tmp_path):
    a = fresh_run_dir("simple", tmp_path)
    b = fresh_run_dir("simple", tmp_path)
    assert a != b and a.is_dir() and b.is_dir()
    assert a.name.startswith("simple-") and b.parent == tmp_path
