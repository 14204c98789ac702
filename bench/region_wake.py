"""What a parallel region costs its threads' wake-up: a region of two equal halves of pure
arithmetic (one per thread), timed against one half alone, for OpenMP waiting passively (the
engine's default), OpenMP spinning, and numba's workqueue; after no gap, and after a serial gap
of about one and four halves (as a step's serial parts leave between its regions).

    .venv/bin/python bench/region_wake.py [--out bench/results]

Each layer runs in its own child process (a threading layer is fixed at a process's first
parallel call). Output: region_wake.txt (and its meta).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402

LAYERS = (("OpenMP, passive wait (the engine's default)", "omp", "passive"),
          ("OpenMP, active wait", "omp", "active"),
          ("workqueue", "workqueue", None))
UNIT = 100_000   # square roots in one half
GAPS = (0, 1, 4)  # serial gap before each region, in halves
CALLS = 300


def child() -> dict:
    import time

    import numpy as np
    from numba import njit, prange

    @njit
    def half(n):
        s = 0.0
        for i in range(n):
            s += np.sqrt(i * 1.0001)
        return s

    @njit(parallel=True)
    def region(n, out):
        for k in prange(2):
            out[k] = half(n)

    out = np.zeros(2)
    region(10, out)
    half(10)
    alone = []
    for _ in range(50):
        t = time.perf_counter()
        half(UNIT)
        alone.append(time.perf_counter() - t)
    result = {"half_us": 1e6 * float(np.median(alone))}
    for gap in GAPS:
        times = []
        for _ in range(CALLS):
            half(gap * UNIT)
            t = time.perf_counter()
            region(UNIT, out)
            times.append(time.perf_counter() - t)
        result[f"gap {gap}"] = [1e6 * float(np.median(times)),
                                1e6 * float(np.percentile(times, 90))]
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child()))
        return 0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"a parallel region of two halves, one per thread ({UNIT} square roots each); "
             f"{os.cpu_count()} cores, load average at start {os.getloadavg()[0]:.2f}; "
             f"median (p90) of {CALLS} calls"]
    for name, layer, policy in LAYERS:
        env = dict(os.environ, NUMBA_NUM_THREADS="2", NUMBA_THREADING_LAYER=layer)
        env.pop("OMP_WAIT_POLICY", None)
        if policy:
            env["OMP_WAIT_POLICY"] = policy
        done = subprocess.run([sys.executable, __file__, "--child"], env=env,
                              capture_output=True, text=True, check=True)
        r = json.loads(done.stdout.strip().splitlines()[-1])
        cells = ", ".join(f"after a gap of {g} halves {r[f'gap {g}'][0]:.0f} "
                          f"({r[f'gap {g}'][1]:.0f}) us" for g in GAPS)
        lines.append(f"  {name}: one half alone {r['half_us']:.0f} us; the region {cells}")
    lines.append("the region's excess over one half is what waking the second thread costs "
                 "(the halves run at once on an idle machine)")
    text = "\n".join(lines) + "\n"
    print(text)
    (out / "region_wake.txt").write_text(text)
    stamp(out, "region_wake", [out / "region_wake.txt"], False,
          {"unit": UNIT, "gaps": list(GAPS), "calls": CALLS}, scenes=[])
    return 0


if __name__ == "__main__":
    sys.exit(main())
