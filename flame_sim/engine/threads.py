"""How many threads the compiled kernels use, fixed at import.

One by default, and then the kernels are compiled without `parallel`: on these 2-core machines
every parallel region hands its work to a pool thread and ends in a barrier, and with any other
load (DDS, a recorder, another process) that thread is often descheduled. Measured here: a
trivial region took 7 ms instead of 0.1 ms under load, two threads ran the candle 15x slower
than one, and even one pool thread cost the ROS node about 1 ms of hand-offs per step.
FLAME_SIM_THREADS=N (N > 1) compiles them parallel: 1.3-1.8x faster from 10k particles up on
a quiet machine (docs/STUDIES.md, section 1a).
"""
import os

import numba

ENGINE_THREADS = max(1, min(numba.config.NUMBA_NUM_THREADS,
                            int(os.environ.get("FLAME_SIM_THREADS", "1") or "1")))
PARALLEL = ENGINE_THREADS > 1
# With threads: below this many particles a step is too short to share; it runs on one.
PARALLEL_MIN_PARTICLES = int(os.environ.get("FLAME_SIM_PARALLEL_MIN", "5000"))


def threads_for(n: int) -> int:
    return ENGINE_THREADS if n >= PARALLEL_MIN_PARTICLES else 1
