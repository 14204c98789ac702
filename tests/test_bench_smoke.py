"""Every bench study runs in --quick mode on tiny sizes and writes its stamped CSV (and PNG).

A smoke test only: it checks that the scripts run end to end and produce readable output that
names the engine commit and parameters it was made with, never their timings (those are noisy
on 2 shared cores and belong in the committed results).
"""
import csv
import json
import os
from pathlib import Path

import pytest
from PIL import Image

from flame_sim import bench_cli


@pytest.mark.parametrize("study", bench_cli.STUDIES)
def test_study_runs_quick_and_writes_stamped_outputs(study, tmp_path, monkeypatch):
    monkeypatch.setenv("FLAME_SIM_BENCH_NO_INSTALL", "1")  # a test never installs packages
    module = bench_cli.load_study(study)
    files = module.run(tmp_path, quick=True)
    csvs = [f for f in files if str(f).endswith(".csv")]
    assert csvs, files
    for f in files:
        assert os.path.getsize(f) > 0, f
    for f in csvs:
        with open(f) as fh:
            rows = list(csv.DictReader(fh))
        assert rows, f
    import provenance  # bench/ is on sys.path once a study is loaded
    now = provenance.engine_commit()
    meta = json.loads((tmp_path / f"{study}.meta.json").read_text())
    assert meta["engine_commit"] == now["commit"] and meta["quick"] is True
    assert meta["parameters"]  # the ModelParameters it ran with
    written = {os.path.basename(f) for f in files} - {f"{study}.meta.json"}
    assert set(meta["files"]) == written
    for f in files:
        if str(f).endswith(".png"):
            assert now["commit"] in Image.open(f).text.get("Comment", ""), f


def test_cli_refuses_an_unknown_study(tmp_path, capsys):
    class Args:
        study = "no_such_study"
        out = str(tmp_path)
        quick = True
    assert bench_cli.main(Args()) == 2
    assert "unknown study" in capsys.readouterr().err


def test_cli_stale_lists_unstamped_results(tmp_path, capsys):
    (tmp_path / "orphan.csv").write_text("a\n1\n")

    class Args:
        study = "stale"
        out = str(tmp_path)
        quick = False
    assert bench_cli.main(Args()) == 0
    assert "stale: " in capsys.readouterr().out


def test_recording_benchmark_runs_and_writes_its_summary(tmp_path):
    # not a bench_cli study (its own command line); exit 1 means "over the 15 % limit", a
    # measured result, where a crash (the import that broke when the package moved) is not
    import subprocess
    import sys
    repo = Path(__file__).resolve().parents[1]
    res = subprocess.run([sys.executable, str(repo / "bench" / "bench_recording.py"),
                          "--duration", "0.2", "--repeats", "1", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, cwd=repo)
    assert res.returncode in (0, 1), res.stderr[-3000:]
    summary = json.loads((tmp_path / "recording_summary.json").read_text())
    assert summary["pass"] == (res.returncode == 0)
    assert summary["per_frame"] and summary["overhead_fraction_both_worst"] >= 0
    assert json.loads((tmp_path / "bench_recording.meta.json").read_text())["files"]


def test_node_ab_runs_quick_and_writes_its_rounds(tmp_path):
    # the node's capacity by setting (bench/node_ab.py, ROS 2): one quick round of two
    # variants, each a real node run; the figures are noisy and not checked, their presence is
    import subprocess
    import sys
    repo = Path(__file__).resolve().parents[1]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    res = subprocess.run([sys.executable, str(repo / "bench" / "node_ab.py"), "--quick",
                          "--scene", "candle", "--spacing", "0.003", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, cwd=repo, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    with open(tmp_path / "node_ab.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["variant"] for r in rows] == ["default (two threads, chooser measuring)",
                                            "MCAP off"]
    assert all(float(r["achieved_rtf"]) > 0 for r in rows)  # /diagnostics came, the node ran
    text = (tmp_path / "node_ab.txt").read_text()
    assert "ratio 1.000" in text and "MCAP off" in text
    meta = json.loads((tmp_path / "node_ab.meta.json").read_text())
    assert set(meta["files"]) == {"node_ab.csv", "node_ab.txt"} and meta["quick"] is True
