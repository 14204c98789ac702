"""How many threads the compiled kernels use, fixed at import.

One by default, and then the kernels are compiled without `parallel` and no thread pool starts.
FLAME_SIM_THREADS=N (N > 1) compiles the density and force passes parallel: each is one parallel
region a step whose particles are cut into chunks of equal cost that the threads claim in turn
(engine/models/paper.py, `claim_chunk`), so a thread held up by other load costs the pass one
chunk, not a fixed half. Below PARALLEL_MIN_PARTICLES particles (gas, solids and ghost air;
FLAME_SIM_PARALLEL_MIN) a step runs on one thread: measured with the other core busy, two
threads ran 0.65-1.0x of one at 2,000-9,600 particles (the candle at 1.45 mm, the 2.7k dam
break) and 0.96-1.35x at 27,000 (the 10.6k dam break), so the rule keeps small steps on one.

The threading layer: NUMBA_THREADING_LAYER as set (the project's scripts set `workqueue`, which
survives a fork); when it is not set, the parallel build asks for OpenMP first, waiting
passively (OMP_WAIT_POLICY=passive unless set): its calling thread works too, and a thread
that sleeps at once leaves the core to the other load. Measured in bench/results/peers*.csv
(README "Figures", "Threads"). GNU OpenMP must not be used in a child forked after its threads
started.
"""
import os

import numba

ENGINE_THREADS = max(1, min(numba.config.NUMBA_NUM_THREADS,
                            int(os.environ.get("FLAME_SIM_THREADS", "1") or "1")))
PARALLEL = ENGINE_THREADS > 1
# With threads: below this many particles a step is too short to share; it runs on one.
PARALLEL_MIN_PARTICLES = int(os.environ.get("FLAME_SIM_PARALLEL_MIN", "20000"))

if PARALLEL:
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")  # read when libgomp loads, later
    if not os.environ.get("NUMBA_THREADING_LAYER"):
        numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]


def threads_for(n: int) -> int:
    return ENGINE_THREADS if n >= PARALLEL_MIN_PARTICLES else 1
