"""The compiled step releases the GIL, so a node's callbacks run while the engine computes."""
import threading
import time

from flame_sim.engine.config import load_scene
from flame_sim.engine.simulation import Simulation


def test_advance_releases_the_gil():
    sim = Simulation(load_scene("candle"))
    sim.advance(0.01)  # compiled already
    worker = threading.Thread(target=sim.advance, args=(0.6,))
    beats = []
    worker.start()
    started = time.perf_counter()
    while worker.is_alive():
        beats.append(time.perf_counter())
        time.sleep(0.001)
    took = time.perf_counter() - started
    gaps = [b - a for a, b in zip(beats, beats[1:])] or [took]
    assert took > 0.05
    # with the GIL held the main thread would stall for the whole call
    assert max(gaps) < 0.5 * took
    assert len(beats) > 10
