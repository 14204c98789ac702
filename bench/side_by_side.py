"""What the A/B benchmarks (render_ab.py, step_ab.py) share: the command line, the base commit
checked out in a temporary worktree, and the header line of their report."""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from provenance import REPO, _git


def parse_args(doc: str, child_args: int, argv=None):
    """--base COMMIT (resolved to its short hash in .base), --rounds, --out; and the hidden
    --child with `child_args` values the parent passes to its child processes."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--base", help="the commit to compare the working tree with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", default=str(REPO / "bench" / "results"))
    ap.add_argument("--child", nargs=child_args, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return a
    if not a.base:
        ap.error("--base COMMIT is required")
    base = _git("rev-parse", "--short", "--verify", f"{a.base}^{{commit}}")
    if not base:
        ap.error(f"--base: {a.base!r} is not a commit of this repository")
    a.base = base
    a.out = Path(a.out)
    a.out.mkdir(parents=True, exist_ok=True)
    return a


def header(what: str, base: str) -> str:
    head = _git("rev-parse", "--short", "HEAD")
    return (f"{what}, base {base} against the working tree (HEAD {head}); {os.cpu_count()} "
            f"cores, load average at start {os.getloadavg()[0]:.2f}")


@contextlib.contextmanager
def base_checkout(base: str):
    """(a temporary folder, the base commit checked out in a worktree inside it); both removed
    afterwards."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        worktree = tmp / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(worktree), base], cwd=REPO,
                       check=True, capture_output=True)
        try:
            yield tmp, worktree
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=REPO,
                           capture_output=True)


def run_child(script: str, repo: Path, args, cache: Path, **env) -> dict:
    """`script --child repo *args` in a child process run in `repo` with its own numba cache
    (and `env` on top): the JSON of its last line of output; its error, named, if it fails."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), **env)
    done = subprocess.run([sys.executable, script, "--child", str(repo), *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=repo)
    if done.returncode != 0:
        raise RuntimeError(f"{repo} {' '.join(map(str, args))}: "
                           f"{done.stderr.strip()[-600:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def run_engine_child(script: str, repo: Path, args, cache: Path, **env) -> dict:
    """run_child for a child that reports the flame_sim it imported (`engine`): refused if
    that is not the checkout's own."""
    result = run_child(script, repo, args, cache, **env)
    if not Path(result.pop("engine")).resolve().is_relative_to(Path(repo).resolve()):
        raise RuntimeError(f"{' '.join(map(str, args))}: the child ran another checkout's "
                           "engine")
    return result


def interleaved_rounds(base: str, rounds: int, cases, run_case) -> list:
    """Rounds of A B A B: in each, every case runs on the base commit's worktree and then on
    the working tree, each side with its own numba cache; run_case(repo, case, cache) gives a
    dict. Returns one {case: {"base": ..., "head": ...}} a round, printing each as it ends."""
    out = []
    with base_checkout(base) as (tmp, worktree):
        for k in range(rounds):
            r = {}
            for case in cases:
                r[case] = {"base": run_case(worktree, case, tmp / "cache_base"),
                           "head": run_case(REPO, case, tmp / "cache_head")}
            out.append(r)
            print(f"round {k}: {json.dumps(r)}", flush=True)
    return out
