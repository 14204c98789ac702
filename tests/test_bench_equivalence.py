"""bench/equivalence.py proves a change of the engine's code leaves its output bit for bit as
it was, and bench/stale.py then counts the older results as current."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
import equivalence  # noqa: E402
import provenance  # noqa: E402
import stale  # noqa: E402


def _dump(path, **arrays):
    np.savez(path, **arrays)
    return path


def test_differences_sees_one_bit_and_shapes_and_missing_arrays(tmp_path):
    x = np.linspace(0.0, 1.0, 7)
    a = _dump(tmp_path / "a.npz", x=x, n=np.arange(3))
    assert equivalence.differences(a, _dump(tmp_path / "b.npz", x=x.copy(),
                                            n=np.arange(3))) == []
    nudged = x.copy()
    nudged[3] = np.nextafter(nudged[3], 2.0)  # one unit in the last place
    assert equivalence.differences(a, _dump(tmp_path / "c.npz", x=nudged,
                                            n=np.arange(3))) == ["x"]
    signed = x.copy()
    signed[0] = -0.0  # equal as numbers, not as bits
    assert equivalence.differences(a, _dump(tmp_path / "d.npz", x=signed,
                                            n=np.arange(3))) == ["x"]
    assert equivalence.differences(a, _dump(tmp_path / "e.npz", x=x,
                                            n=np.arange(4))) == ["n"]
    assert equivalence.differences(a, _dump(tmp_path / "f.npz", x=x)) == ["n"]


def test_proofs_chain_and_bad_records_are_ignored(tmp_path):
    path = tmp_path / "equivalence.json"
    assert not equivalence.proven_same("A", "B", path)  # no file: no proof
    path.write_text(json.dumps([{"base_fingerprint": "A", "fingerprint": "B", "speed": "same"},
                                {"base_fingerprint": "C", "fingerprint": "B", "speed": "same"},
                                "not a record", {"fingerprint": "D"},
                                {"base_fingerprint": 1, "fingerprint": ["D"]}]))
    assert equivalence.proven_same("A", "B", path)
    assert equivalence.proven_same("A", "C", path)  # A = B = C
    assert equivalence.proven_same("B", "A", path)
    assert not equivalence.proven_same("A", "D", path)
    assert not equivalence.proven_same(None, "B", path)
    assert equivalence.proven_same("E", "E", path)
    path.write_text("{not json")
    assert not equivalence.proven_same("A", "B", path)


def test_a_speed_change_on_the_chain_is_reported(tmp_path):
    path = tmp_path / "equivalence.json"
    path.write_text(json.dumps([{"base_fingerprint": "A", "fingerprint": "B", "speed": "same"},
                                {"base_fingerprint": "B", "fingerprint": "C",
                                 "speed": "changed"},
                                {"base_fingerprint": "C", "fingerprint": "D"},  # no word
                                {"base_fingerprint": "A", "fingerprint": "E", "speed": "same"},
                                {"base_fingerprint": "E", "fingerprint": "C",
                                 "speed": "same"}]))
    assert equivalence.proof("A", "B", path) == "same"
    assert equivalence.proof("A", "C", path) == "same"  # through E: a same-speed chain
    assert equivalence.proof("B", "C", path) == "same"  # B = A = E = C at the same speed
    assert equivalence.proof("C", "D", path) == "changed"  # a record without the word
    assert equivalence.proof("A", "D", path) == "changed"
    assert equivalence.proof("A", "F", path) is None


def test_stale_counts_results_of_a_proven_engine_as_current(tmp_path, monkeypatch):
    record = tmp_path / "equivalence.json"
    monkeypatch.setattr(equivalence, "RECORD", record)
    codes = {None: "now-code", "a" * 40: "old-code"}
    monkeypatch.setattr(stale, "engine_fingerprint", lambda commit=None: codes.get(commit))
    meta = {"engine_commit": "a" * 40, "engine_dirty": False}
    assert stale.same_engine_code(meta) is None
    record.write_text(json.dumps([{"base_fingerprint": "old-code",
                                   "fingerprint": "now-code", "speed": "same"}]))
    assert stale.same_engine_code(meta) == "same"
    assert stale.same_engine_code({**meta, "engine_dirty": True}) is None
    # the record is about engines, not a result of one: never listed as a results file
    results = tmp_path / "results"
    results.mkdir()
    for name in ("times.csv", "flame.csv", "equivalence.json"):
        (results / name).write_text("a\n")
    assert [p.name for p in provenance.results_files(results)] == ["flame.csv", "times.csv"]
    # after a proven speed change, only results without timings stay current
    record.write_text(json.dumps([{"base_fingerprint": "old-code",
                                   "fingerprint": "now-code", "speed": "changed"}]))
    for study, name in (("engine_speed", "times.csv"), ("physics", "flame.csv")):
        stamp = {**meta, "study": study, "files": [name]}
        (results / f"{study}.meta.json").write_text(json.dumps(stamp))
    monkeypatch.setattr(stale, "engine_commit", lambda: {"commit": "b" * 40, "short": "b" * 7,
                                                         "dirty": False})
    lines = stale.report(results, show_all=True)
    assert [x for x in lines if "times.csv" in x][0].startswith("stale: "), lines
    assert "same output" in [x for x in lines if "times.csv" in x][0]
    assert [x for x in lines if "flame.csv" in x][0].startswith("current: "), lines


def test_the_working_tree_reproduces_its_own_commit_end_to_end(tmp_path):
    # the engine of HEAD in a worktree against the working tree's, one short case; a tree
    # with uncommitted engine changes may differ, so then only the run is checked
    record = tmp_path / "equivalence.json"
    worktrees = provenance._git("worktree", "list")
    res = subprocess.run([sys.executable, str(REPO / "bench" / "equivalence.py"), "--base",
                          "HEAD", "--speed", "same", "--scenes", "candle", "--models",
                          "physical", "--threads", "1", "--sim-s", "0.02", "--record",
                          str(record)],
                         capture_output=True, text=True, timeout=900, cwd=REPO)
    assert "candle         physical  1 thread(s): " in res.stdout, res.stdout + res.stderr
    dirty = provenance._engine_commit_now()["dirty"]
    if not dirty:
        assert res.returncode == 0 and "identical" in res.stdout, res.stdout + res.stderr
        entry = json.loads(record.read_text())[-1]
        assert entry["fingerprint"] == provenance.engine_fingerprint(None)
        assert entry["cases"] == ["candle/physical/1 thread"]
    assert provenance._git("worktree", "list") == worktrees  # the temporary one is gone
