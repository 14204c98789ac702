"""Every bench study runs in --quick mode on tiny sizes and writes its CSV (and PNG).

A smoke test only: it checks that the scripts run end to end and produce readable output,
never their timings (those are noisy on 2 shared cores and belong in the committed results).
"""
import csv
import os

import pytest

from flame_sim import bench_cli


@pytest.mark.parametrize("study", bench_cli.STUDIES)
def test_study_runs_quick_and_writes_csv(study, tmp_path, monkeypatch):
    monkeypatch.setenv("FLAME_SIM_BENCH_NO_INSTALL", "1")  # a test never installs packages
    files = bench_cli.load_study(study).run(tmp_path, quick=True)
    csvs = [f for f in files if str(f).endswith(".csv")]
    assert csvs, files
    for f in files:
        assert os.path.getsize(f) > 0, f
    for f in csvs:
        with open(f) as fh:
            rows = list(csv.DictReader(fh))
        assert rows, f


def test_cli_refuses_an_unknown_study(tmp_path, capsys):
    class Args:
        study = "no_such_study"
        out = str(tmp_path)
        quick = True
    assert bench_cli.main(Args()) == 2
    assert "unknown study" in capsys.readouterr().err
