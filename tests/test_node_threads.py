"""The `flame_sim_node` command gives the engine two threads unless told otherwise, and the
parallel build keeps its numba cache apart from the serial one's (engine/threads.py)."""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# a stand-in for the node module: reports the engine build the command's main imported
_STUB = r"""
import sys, types
stub = types.ModuleType("flame_sim.ros.node")
def main(argv=None):
    from flame_sim.engine import threads
    import numba
    print(threads.ENGINE_THREADS, threads.PARALLEL, sep="\n")
    print(numba.config.CACHE_DIR)
    return 0
stub.main = main
sys.modules["flame_sim.ros.node"] = stub
from flame_sim.ros import command
sys.exit(command.main())
"""


def _run(tmp_path, **env_changes):
    env = {k: v for k, v in os.environ.items()
           if k not in ("FLAME_SIM_THREADS", "NUMBA_CACHE_DIR")}
    env.update(XDG_CACHE_HOME=str(tmp_path), PYTHONPATH=str(REPO), **env_changes)
    out = subprocess.run([sys.executable, "-c", _STUB], env=env, capture_output=True,
                         text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    threads, parallel, cache = out.stdout.split("\n")[:3]
    return int(threads), parallel == "True", cache


def test_the_node_command_runs_the_engine_on_two_threads_by_default(tmp_path):
    threads, parallel, cache = _run(tmp_path)
    if (os.cpu_count() or 1) >= 2:
        assert (threads, parallel) == (2, True)
        # the parallel build caches apart, so a one-thread `flame-sim run` keeps its own
        assert Path(cache) == tmp_path / "flame_sim" / "numba-parallel"
    else:
        assert (threads, parallel) == (1, False)


def test_the_environment_still_decides(tmp_path):
    assert _run(tmp_path, FLAME_SIM_THREADS="1")[:2] == (1, False)
    own = tmp_path / "own_cache"
    threads, parallel, cache = _run(tmp_path, FLAME_SIM_THREADS="2",
                                    NUMBA_CACHE_DIR=str(own))
    assert Path(cache) == own  # a cache the user set is kept
