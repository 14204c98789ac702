"""The `flame_sim_node` command: the node, with the engine's kernels on two threads unless the
environment says otherwise (FLAME_SIM_THREADS; engine/threads.py).

A node is the product's real-time path, and on two cores the engine's two threads carry the
physical candle at the paper's resolution in real time where one does not (README,
"Threads"); their thread chooser falls back to one thread where the machine's other load
makes two slower. `flame-sim run` and the studies keep one thread: their figures are then the
serial build's. The threads must be chosen before the engine is imported, hence this module.
"""
import os
import sys


def default_threads() -> str:
    return "2" if (os.cpu_count() or 1) >= 2 else "1"


def main(argv=None) -> int:
    os.environ.setdefault("FLAME_SIM_THREADS", default_threads())
    from flame_sim.ros.node import main as node_main
    return node_main(argv)


if __name__ == "__main__":
    sys.exit(main())
