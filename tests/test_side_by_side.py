"""The A/B benchmarks' shared set-up (bench/side_by_side.py): a bad --base is refused with its
name, a good one resolves to its commit, and the base is checked out only while it is used."""
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
import side_by_side  # noqa: E402


def test_a_base_that_is_no_commit_is_refused_by_name(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        side_by_side.parse_args("doc", 2, ["--base", "no-such-commit", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "'no-such-commit' is not a commit" in capsys.readouterr().err


def test_the_base_is_checked_out_while_used_and_removed_after(tmp_path):
    a = side_by_side.parse_args("doc", 2, ["--base", "HEAD", "--out", str(tmp_path / "o")])
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, text=True,
                          capture_output=True, check=True).stdout.strip()
    assert a.base == head and a.out.is_dir()
    with side_by_side.base_checkout(a.base) as (tmp, worktree):
        assert (worktree / "flame_sim" / "engine" / "step.py").is_file()
        inside = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=worktree,
                                text=True, capture_output=True, check=True).stdout.strip()
        assert inside == head
    assert not worktree.exists()
    listed = subprocess.run(["git", "worktree", "list"], cwd=REPO, text=True,
                            capture_output=True, check=True).stdout
    assert str(worktree) not in listed
