"""Does a change of the engine's code leave its output exactly as it was?

Runs every scene on both models, on one thread and on two (the thread rule fixed), for a stretch
of simulated time, once with the engine of a base commit (checked out in a temporary git
worktree, with its own numba cache) and once with the engine of the working tree, and compares
the two final states bit for bit: every particle field, the counters, the monitor, the books
(ledger), the time and the step count.

When every case is identical, the pair of code fingerprints (provenance.engine_fingerprint) is
added to bench/results/equivalence.json, with the author's word on the speed: `--speed same`
(a refactor, a corrected help string: the compiled kernels do the same work) or `--speed
changed` (a faster loop that does the same arithmetic in the same order). bench/stale.py then
counts results stamped on the base engine as current on this one, except, after a speed
change, the timings in them: those results are listed as stale with "same output", since only
their wall times are the older code's. A case that differs in any bit records nothing.

Run: python bench/equivalence.py --base <commit> --speed same|changed [--sim-s 0.3]
     [--threads 1 2] [--scenes ...]
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import side_by_side  # noqa: E402
from provenance import REPO, _git, engine_fingerprint, machine  # noqa: E402

RECORD = REPO / "bench" / "results" / "equivalence.json"
MODELS = ("physical", "paper")
# the arrays of a Simulation compared besides its particle fields (sim.fields, first n rows)
STATE_ARRAYS = ("counters", "monitor", "ledger")


def dump_state(sim, path):
    """The state of `sim` as an .npz: each particle field's first n rows and STATE_ARRAYS."""
    import numpy as np
    n = sim.n
    arrays = {f"field_{name}": np.asarray(a[:n])
              for name, a in zip(sim.fields._fields, sim.fields)}
    for name in STATE_ARRAYS:
        arrays[name] = np.asarray(getattr(sim, name))
    arrays["time_steps"] = np.array([sim.time, float(sim.steps)])
    np.savez(path, **arrays)


def child(cases, sim_s, out_dir):
    """Runs in the engine tree under test (its root first on sys.path): each case's state."""
    import flame_sim
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    print(f"engine from {Path(flame_sim.__file__).resolve().parent}", flush=True)
    for scene, model in cases:
        sim = Simulation(load_scene(scene, {"model": model}))
        sim.advance(sim_s)
        dump_state(sim, Path(out_dir) / f"{scene}-{model}.npz")


def differences(a_path, b_path) -> list:
    """The names of the arrays that differ between two dumps (shape, dtype or any bit; NaN
    equals NaN in the same place), and those only one of them has."""
    import numpy as np  # here, so that bench/stale.py needs only the standard library
    with np.load(a_path) as a, np.load(b_path) as b:
        names = sorted(set(a.files) | set(b.files))
        out = []
        for name in names:
            if name not in a.files or name not in b.files:
                out.append(name)
                continue
            x, y = a[name], b[name]
            if x.dtype != y.dtype or x.shape != y.shape:
                out.append(name)
            elif x.dtype.kind == "f":
                # bitwise: -0.0 and 0.0 differ, NaNs of the same bits are equal
                if not np.array_equal(x.view(np.uint8), y.view(np.uint8)):
                    out.append(name)
            elif not np.array_equal(x, y):
                out.append(name)
        return out


def run_tree(root, cases, sim_s, threads, out_dir, cache_dir):
    """Run `cases` with the engine at `root` on `threads` threads (fixed rule)."""
    env = dict(os.environ, PYTHONPATH=str(root), FLAME_SIM_THREADS=str(threads),
               FLAME_SIM_THREAD_RULE="fixed")
    if cache_dir is not None:  # the base's kernels apart from the tree's (same file names)
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    code = ("import sys, json; sys.path.insert(0, sys.argv[1]); "
            "import equivalence; equivalence.child(json.loads(sys.argv[2]), "
            "float(sys.argv[3]), sys.argv[4])")
    res = subprocess.run([sys.executable, "-c", code, str(Path(__file__).resolve().parent),
                          json.dumps(cases), str(sim_s), str(out_dir)], cwd=root, env=env,
                         capture_output=True, text=True, timeout=3600)
    if res.returncode != 0:
        raise SystemExit(f"equivalence: the engine at {root} failed:\n{res.stderr[-3000:]}")
    where = res.stdout.splitlines()[0] if res.stdout else ""
    expected = str(Path(root).resolve() / "flame_sim")
    if expected not in where:
        raise SystemExit(f"equivalence: ran the wrong engine ({where!r}, wanted {expected})")


def compare(base, cases, sim_s, thread_counts) -> list:
    """[(scene, model, threads, differing array names)] for every case."""
    commit = _git("rev-parse", "--verify", f"{base}^{{commit}}")
    if not commit:
        raise SystemExit(f"equivalence: no commit {base!r}")
    rows = []
    with side_by_side.base_checkout(commit) as (tmp, worktree):
        for threads in thread_counts:
            dumps = {}
            for label, root, cache in (("base", worktree, tmp / "cache-base"),
                                       ("tree", REPO, None)):
                out = tmp / f"{label}-{threads}"
                out.mkdir()
                run_tree(root, cases, sim_s, threads, out, cache)
                dumps[label] = out
            for scene, model in cases:
                name = f"{scene}-{model}.npz"
                rows.append((scene, model, threads,
                             differences(dumps["base"] / name, dumps["tree"] / name)))
    return rows


def record(base, rows, sim_s, speed, path=None) -> dict:
    """Append a proof to `path` (RECORD by default; only called when every case is
    identical)."""
    path = path or RECORD
    commit = _git("rev-parse", f"{base}^{{commit}}")
    entry = {"base_commit": commit, "base_fingerprint": engine_fingerprint(commit),
             "fingerprint": engine_fingerprint(None), "speed": speed, "sim_s": sim_s,
             "cases": [f"{s}/{m}/{t} thread{'s' if t > 1 else ''}" for s, m, t, _ in rows],
             "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
             "machine": machine(), "command": "python bench/equivalence.py " +
             " ".join(sys.argv[1:])}
    records = load_records(path)
    records.append(entry)
    Path(path).write_text(json.dumps(records, indent=1) + "\n")
    return entry


def load_records(path=None) -> list:
    try:
        path = path or RECORD
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return []
    return data if isinstance(data, list) else []


def proof(then: str | None, now: str | None, path=None) -> str | None:
    """How the engine code `now` is proven to give exactly the output of the code `then`,
    through a chain of recorded proofs: "same" where a chain of `--speed same` records links
    them (or the codes are equal), "changed" where only a chain through a speed change does
    (a record without the word counts as one), None where none does."""
    if not then or not now:
        return None
    if then == now:
        return "same"
    links = {"same": {}, "any": {}}
    for r in load_records(path):
        if not isinstance(r, dict):
            continue
        a, b = r.get("base_fingerprint"), r.get("fingerprint")
        if not (isinstance(a, str) and isinstance(b, str) and a and b):
            continue
        kinds = ("same", "any") if r.get("speed") == "same" else ("any",)
        for kind in kinds:
            links[kind].setdefault(a, set()).add(b)
            links[kind].setdefault(b, set()).add(a)
    for kind, answer in (("same", "same"), ("any", "changed")):
        seen, todo = {then}, [then]
        while todo:
            for nxt in links[kind].get(todo.pop(), ()):
                if nxt == now:
                    return answer
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
    return None


def proven_same(then: str | None, now: str | None, path=None) -> bool:
    """Is the output of code `now` proven to be that of code `then` (at any speed)?"""
    return proof(then, now, path) is not None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, help="the commit whose engine is the reference")
    ap.add_argument("--speed", required=True, choices=("same", "changed"),
                    help="the author's word: does the change alter the engine's speed? "
                         "('changed' keeps the older results' timings marked stale)")
    ap.add_argument("--sim-s", type=float, default=0.3, help="simulated seconds per case")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--scenes", nargs="+", default=None)
    ap.add_argument("--models", nargs="+", default=list(MODELS))
    ap.add_argument("--record", default=None, help=f"default {RECORD}")
    ap.add_argument("--no-record", action="store_true", help="compare only")
    a = ap.parse_args(argv)
    from flame_sim.engine.config import SCENE_NAMES
    scenes = a.scenes or list(SCENE_NAMES)
    cases = [(s, m) for s in scenes for m in a.models]
    rows = compare(a.base, cases, a.sim_s, a.threads)
    for scene, model, threads, diff in rows:
        print(f"{scene:14s} {model:9s} {threads} thread(s): "
              f"{'identical' if not diff else 'DIFFERENT: ' + ', '.join(diff)}")
    same = all(not d for *_, d in rows)
    if same and not a.no_record:
        entry = record(a.base, rows, a.sim_s, a.speed, a.record)
        print(f"recorded: {entry['base_fingerprint'][:12]} -> {entry['fingerprint'][:12]} "
              f"in {a.record or RECORD}")
    print("identical" if same else "different: nothing recorded")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
