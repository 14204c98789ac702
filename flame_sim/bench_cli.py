"""`flame-sim bench [study] [--out DIR] [--quick]`: runs the studies in bench/ (issues 5, 12);
`flame-sim bench stale` lists the results made on an older engine (bench/stale.py).

The bench scripts live beside the package in the repository (bench/*.py), not in the package:
they are studies of the engine, with bench-only dependencies (pysplishsplash). Each exposes
run(out, quick) and returns the files it wrote.
"""
from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

# 'all' runs them in this order (convergence before pareto: pareto reads its reference).
STUDIES = ("engine_speed", "accuracy", "convergence", "stability", "stress", "pareto",
           "physics", "economy", "peers", "model_gates")


def bench_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "bench"


def load_study(name: str):
    path = bench_dir() / f"{name}.py"
    if not path.exists():
        raise SystemExit(f"bench: no study {name!r} at {path} (known: {', '.join(STUDIES)})")
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))
    # Imported under its own importable name: numba's cache (cache=True, as in engine_speed)
    # records the module by name and imports it again when a later process loads the cache,
    # so a module made from a file spec is found in the run that wrote the cache but not in
    # the next one ("No module named '<dynamic>'").
    module = importlib.import_module(name)
    if Path(module.__file__).resolve() != path.resolve():
        raise SystemExit(f"bench: study {name!r} is shadowed by {module.__file__}")
    return module


def main(args) -> int:
    study = getattr(args, "study", "all") or "all"
    out = Path(getattr(args, "out", None) or bench_dir() / "results")
    quick = bool(getattr(args, "quick", False))
    if study == "stale":
        return load_study("stale").main(["--results", str(out)])
    names = STUDIES if study == "all" else (study,)
    for name in names:
        if name not in STUDIES:
            print(f"bench: unknown study {name!r} (known: all, stale, {', '.join(STUDIES)})",
                  file=sys.stderr)
            return 2
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        t0 = time.perf_counter()
        files = load_study(name).run(out, quick)
        print(f"[{name}] {time.perf_counter() - t0:.1f} s:", ", ".join(str(f) for f in files),
              flush=True)
    return 0
