"""How many threads the compiled kernels use: the build fixed at import, the count per slice of
steps chosen by measurement.

One by default (`flame_sim_node` sets two: ros/command.py), and then the kernels are compiled
without `parallel` and no thread pool starts. FLAME_SIM_THREADS=N (N > 1) compiles the density
and force passes parallel: their particles are cut into chunks of equal cost that the threads
claim in turn (engine/models/paper.py, `claim_chunk`), so a thread held up by other load costs
the pass one chunk, not a fixed half. Each model runs both passes and the time step between
them in one parallel region a step (models/*.density_dt_force_pass), since each region pays
for waking its threads.

Whether N threads beat one depends on the load as much as on the size (issue 9: a robot's graph
is never idle). Measured on the physical candle at 1.45 mm (3,000 particles with the ghost air,
2 cores, bench/results/peers_candle.csv, engine 217fa53): two OpenMP threads 1.14-1.43x of one
on an idle machine, 0.80-0.90x with the other core busy (workqueue's two: 0.88-0.97x and
0.72-0.78x). So no particle count is right for both, and ThreadChooser measures instead: it
runs slices of steps on each count in turn, keeps the one with the lower wall time per
particle-step, and tries the other again every few seconds of wall time, so a change of load
moves it. Below PARALLEL_MIN_PARTICLES particles (gas, solids and ghost air;
FLAME_SIM_PARALLEL_MIN) a step always runs on one thread and nothing is tried.
FLAME_SIM_THREAD_RULE=fixed uses all N above that floor, without measuring (the raw kernels'
benchmarks).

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
PARALLEL_MIN_PARTICLES = int(os.environ.get("FLAME_SIM_PARALLEL_MIN", "2000"))
THREAD_RULE = os.environ.get("FLAME_SIM_THREAD_RULE", "measure")

# Where the parallel build caches its compiled kernels when NUMBA_CACHE_DIR is not set: apart
# from the serial build's (beside the sources), since the cache is stamped with the build and
# each build would otherwise drop the other's (engine/_numba_cache.py): a node on two threads
# and a one-thread `flame-sim run` would each recompile after the other.
PARALLEL_CACHE_DIR = os.path.join(os.environ.get("XDG_CACHE_HOME")
                                  or os.path.join(os.path.expanduser("~"), ".cache"),
                                  "flame_sim", "numba-parallel")

if PARALLEL:
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")  # read when libgomp loads, later
    if not os.environ.get("NUMBA_THREADING_LAYER"):
        numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
    if not numba.config.CACHE_DIR:  # read as each kernel is decorated, after this import
        numba.config.CACHE_DIR = PARALLEL_CACHE_DIR


class ThreadChooser:
    """Picks the thread count of each slice of steps (1 or `threads`) by measured cost.

    A window is a run of slices on one count; its cost is its wall time per particle-step,
    the window's first slice left out (a switch wakes threads and cools caches). After a
    window of `explore_s` on each count it keeps the cheaper (the other must be cheaper by
    `margin` to take over), runs it for `exploit_s`, then measures the other again for
    `explore_s`. Costs are always the latest window's, so a change of load is seen within
    one cycle; the exploring costs at most explore_s / exploit_s of the slower count's excess.
    Windows are long because this machine's noise is: successive 0.15 s windows of one count
    on the candle differed by up to 30 %, more than the two counts differ.
    """
    SLICE_STEPS = 8  # steps per call of the compiled loop while choosing (about 10-40 ms)

    def __init__(self, threads=ENGINE_THREADS, floor=PARALLEL_MIN_PARTICLES,
                 rule=THREAD_RULE, explore_s=0.4, exploit_s=4.0, margin=0.03):
        if rule not in ("measure", "fixed"):
            raise ValueError(f"FLAME_SIM_THREAD_RULE: 'measure' or 'fixed', got {rule!r}")
        self.options = (1, threads) if threads > 1 else (1,)
        self.floor = floor
        self.rule = rule
        self.explore_s = explore_s
        self.exploit_s = exploit_s
        self.margin = margin
        self.cost = {k: None for k in self.options}  # s per particle-step, latest window
        self.best = self.options[-1]
        self.current = self.options[0]
        self._window = self._new_window()
        self.switches = 0

    @property
    def measuring(self) -> bool:
        return self.rule == "measure" and len(self.options) > 1

    def slice_steps(self, n: int):
        """Steps per compiled call: short slices only while there is a choice to make."""
        return self.SLICE_STEPS if self.measuring and n >= self.floor else None

    def choose(self, n: int) -> int:
        if len(self.options) == 1 or n < self.floor:
            return 1
        if self.rule == "fixed":
            return self.options[-1]
        return self.current

    def record(self, n: int, threads: int, steps: int, wall_s: float):
        """One slice's measurement (n particles, steps taken on `threads`); ends the window
        and picks the next count when it is due. Slices below the floor are not measured."""
        particle_steps = n * steps
        if (not self.measuring or n < self.floor or threads != self.current
                or particle_steps <= 0):
            return
        w = self._window
        w["slices"] += 1
        if w["slices"] > 1:  # the first slice after a switch pays for the switch
            w["wall"] += wall_s
            w["work"] += particle_steps
        first_round = None in self.cost.values()
        exploring = self.current != self.best or first_round
        if w["wall"] < (self.explore_s if exploring else self.exploit_s):
            return
        self.cost[self.current] = w["wall"] / w["work"]
        if None in self.cost.values():  # first round: measure every count once
            nxt = next(k for k in self.options if self.cost[k] is None)
        elif first_round:
            self.best = min(self.options, key=lambda k: self.cost[k])
            nxt = self.best
        elif self.current == self.best:  # kept long enough: measure the other again
            nxt = self._other(self.best)
        else:  # the other was measured again: it takes over only if clearly cheaper
            if self.cost[self.current] * (1.0 + self.margin) < self.cost[self.best]:
                self.best = self.current
            nxt = self.best
        if nxt != self.current:
            self.switches += 1
        self.current = nxt
        self._window = self._new_window()

    def _other(self, k):
        return next(o for o in self.options if o != k)

    @staticmethod
    def _new_window():
        return {"slices": 0, "wall": 0.0, "work": 0}

    def summary(self) -> dict:
        ns = {str(k): (None if v is None else v * 1e9) for k, v in self.cost.items()}
        return {"threads_now": self.current if self.rule == "measure" else self.options[-1],
                "rule": self.rule, "ns_per_particle_step": ns, "switches": self.switches}
