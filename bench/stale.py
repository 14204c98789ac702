"""Which results were made on an older engine than the current one.

Prints one `stale: <file> (<commit>)` line per results file under bench/results whose stamp
(the <study>.meta.json beside it, written by bench/provenance.py) names another engine commit
than the last commit touching flame_sim/engine, or an engine tree with uncommitted changes,
unless the engine's code is the same as at the stamp's commit (provenance.engine_fingerprint:
the syntax trees without docstrings, so comments and docstrings do not count) or is proven to
give exactly its output (bench/equivalence.py's records in bench/results/equivalence.json;
after a proven speed change a result with timings stays listed, marked "same output");
`(unstamped)` where no stamp names the file. Always exits 0: it informs, it does not fail.
`--all` also prints `current: <file> (<commit>)` lines (with `, quick` for smoke-test runs and
`, same code` where the commit differs but the code, or its output, does not).

`--mark-legacy` stamps files that predate stamping: each gets the engine commit that was
current when the file was last committed (inferred from git history, marked "inferred").

Run: python bench/stale.py [--all] [--results DIR] [--mark-legacy]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from equivalence import proof  # noqa: E402
from provenance import (META_SUFFIX, REPO, _git, engine_commit,  # noqa: E402
                        engine_fingerprint, read_stamps, results_files)

# which script wrote a legacy file, by the start of its name
LEGACY_PREFIXES = {"accuracy": "accuracy", "economy": "economy", "engine_speed": "engine_speed",
                   "node_": "bench_node", "recording": "bench_recording", "pareto": "pareto",
                   "peers": "peers", "physics": "physics", "stability": "stability",
                   "stress": "stress"}


# the engine's files before they moved into flame_sim/engine (commit f9d51e0)
OLD_ENGINE_PATHS = [f"flame_sim/{m}.py" for m in (
    "_numba_cache", "combustion", "config", "kernels", "model", "neighbors", "particles",
    "resampling", "simulation", "solids", "sph", "threads")]


# Studies whose outputs hold no wall time: after a proven speed change their results stay
# current (every other study's files have a timing column or line somewhere).
TIMING_FREE_STUDIES = ("accuracy", "merge_spacing", "physics")


def label(meta: dict) -> str:
    commit = meta.get("engine_commit") or "unknown"
    return commit[:7] + ("+dirty" if meta.get("engine_dirty") else "")


def report(results_dir, show_all=False) -> list:
    now = engine_commit()
    stamps = read_stamps(results_dir)
    lines = []
    for path in results_files(results_dir):
        rel = _display(path)
        meta = stamps.get(path.name)
        if meta is None:
            lines.append(f"stale: {rel} (unstamped)")
            continue
        current = (meta.get("engine_commit") == now["commit"] and not meta.get("engine_dirty")
                   and not now["dirty"])
        same = None if current else same_engine_code(meta)
        if same == "changed" and meta.get("study") not in TIMING_FREE_STUDIES:
            lines.append(f"stale: {rel} ({label(meta)}, same output: only its timings are "
                         "the older code's)")
        elif not current and not same:
            lines.append(f"stale: {rel} ({label(meta)})")
        elif show_all:
            lines.append(f"current: {rel} ({label(meta)}{', quick' if meta.get('quick') else ''}"
                         f"{', same code' if same else ''})")
    return lines


def same_engine_code(meta: dict) -> str | None:
    """Is the engine's code now (the working tree) the code of the stamp's clean commit, or
    proven to give its output? "same" (the same code, or proven at the same speed),
    "changed" (proven through a speed change: equivalence.proof), None (neither)."""
    commit = meta.get("engine_commit")
    if not commit or meta.get("engine_dirty") or commit == "unknown":
        return None
    then = engine_fingerprint(commit)
    if then is None:
        return None
    return proof(then, engine_fingerprint(None))


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def mark_legacy(results_dir) -> list:
    """Stamp every unstamped file with the engine commit of its last commit; returns the metas
    written (one per study, merged into an existing one of that study)."""
    results_dir = Path(results_dir)
    stamps = read_stamps(results_dir)
    by_study = {}
    for path in results_files(results_dir):
        if path.name in stamps:
            continue
        study = next((s for p, s in LEGACY_PREFIXES.items() if path.name.startswith(p)),
                     "legacy")
        by_study.setdefault(study, []).append(path)
    written = []
    for study, paths in by_study.items():
        meta_path = results_dir / f"{study}{META_SUFFIX}"
        # one commit per study: the engine as of the newest of its files' last commits
        file_commits = [_git("log", "-1", "--format=%H", "--", str(p)) for p in paths]
        newest = max((c for c in file_commits if c),
                     key=lambda c: int(_git("show", "-s", "--format=%ct", c) or 0), default="")
        engine = _git("log", "-1", "--format=%H", newest, "--", "flame_sim/engine",
                      *OLD_ENGINE_PATHS) if newest else ""
        meta = {"study": study, "engine_commit": engine or "unknown", "engine_dirty": False,
                "inferred": True, "quick": False,
                "note": "made before results were stamped; engine commit inferred from the "
                        f"commit that last changed these files ({newest[:7] or 'none'})",
                "files": sorted(p.name for p in paths)}
        if meta_path.exists():
            old = json.loads(meta_path.read_text())
            meta["files"] = sorted(set(old.get("files", [])) | set(meta["files"]))
        meta_path.write_text(json.dumps(meta, indent=1) + "\n")
        written.append(meta_path)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", default=str(Path(__file__).resolve().parent / "results"))
    ap.add_argument("--all", action="store_true", help="also list the current results")
    ap.add_argument("--mark-legacy", action="store_true",
                    help="stamp files that predate stamping (engine commit from git history)")
    a = ap.parse_args(argv)
    if a.mark_legacy:
        for p in mark_legacy(a.results):
            print(f"marked: {_display(p)}")
    now = engine_commit()
    print(f"# engine now: {now['short']}{'+dirty' if now['dirty'] else ''}", file=sys.stderr)
    for line in report(a.results, a.all):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
