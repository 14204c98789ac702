"""The thread chooser (engine/threads.py) keeps the thread count that measures cheaper, finds
the other again when the load changes, and spends little time on the slower one. Driven here by
a synthetic machine whose cost per particle-step for each count is set by the test."""
import pytest

from flame_sim.engine.threads import ThreadChooser

N = 3000
STEPS = 8


def drive(chooser, cost_of, wall_s, n=N):
    """Run slices until wall_s of synthetic wall time; returns the wall spent per count."""
    spent = {1: 0.0, 2: 0.0}
    t = 0.0
    while t < wall_s:
        k = chooser.choose(n)
        wall = n * STEPS * cost_of(k)
        chooser.record(n, k, STEPS, wall)
        spent[k] += wall
        t += wall
    return spent


def test_keeps_the_cheaper_count_and_spends_little_on_the_other():
    chooser = ThreadChooser(threads=2, floor=1000, rule="measure", explore_s=0.15, exploit_s=2.0)
    costs = {1: 1.0e-6, 2: 0.75e-6}  # two threads 1.33x faster (an idle machine)
    spent = drive(chooser, costs.get, 30.0)
    assert chooser.choose(N) == 2
    assert chooser.best == 2
    # after the first round, the other count runs one explore window per exploit window
    assert spent[1] / (spent[1] + spent[2]) < 0.15 / 2.0 + 0.05
    assert chooser.cost[1] == pytest.approx(1.0e-6) and chooser.cost[2] == pytest.approx(0.75e-6)


def test_moves_when_the_load_changes():
    chooser = ThreadChooser(threads=2, floor=1000, rule="measure", explore_s=0.15, exploit_s=2.0)
    idle = {1: 1.0e-6, 2: 0.75e-6}
    busy = {1: 1.0e-6, 2: 1.25e-6}  # the other core taken: two threads lose
    drive(chooser, idle.get, 10.0)
    assert chooser.choose(N) == 2
    spent = drive(chooser, busy.get, 6.0)  # within one exploit cycle and a probe
    assert chooser.choose(N) == 1
    tail = drive(chooser, busy.get, 20.0)
    assert tail[2] / (tail[1] + tail[2]) < 0.15 / 2.0 + 0.05
    drive(chooser, idle.get, 6.0)
    assert chooser.choose(N) == 2
    assert chooser.switches >= 4
    assert spent[1] > 0


def test_a_small_difference_does_not_flip_it():
    chooser = ThreadChooser(threads=2, floor=1000, rule="measure", explore_s=0.15, exploit_s=2.0,
                            margin=0.03)
    drive(chooser, {1: 1.0e-6, 2: 0.9e-6}.get, 5.0)
    assert chooser.best == 2
    drive(chooser, {1: 0.99e-6, 2: 1.0e-6}.get, 20.0)  # one thread 1 % cheaper: within margin
    assert chooser.best == 2


def test_first_slice_after_a_switch_is_not_counted():
    chooser = ThreadChooser(threads=2, floor=1000, rule="measure", explore_s=0.15, exploit_s=2.0)
    chooser.record(N, 1, STEPS, 10.0)  # a huge first slice (threads waking, a compile)
    assert chooser._window["wall"] == 0.0
    drive(chooser, {1: 1.0e-6, 2: 2.0e-6}.get, 5.0)
    assert chooser.cost[1] == pytest.approx(1.0e-6)


def test_below_the_floor_one_thread_and_no_slicing():
    chooser = ThreadChooser(threads=2, floor=5000, rule="measure")
    assert chooser.choose(4999) == 1
    assert chooser.slice_steps(4999) is None
    assert chooser.slice_steps(5000) == ThreadChooser.SLICE_STEPS
    drive(chooser, {1: 1.0e-6, 2: 0.5e-6}.get, 5.0, n=4000)
    assert chooser.cost == {1: None, 2: None}  # nothing measured, nothing tried


def test_fixed_rule_and_serial_build():
    fixed = ThreadChooser(threads=2, floor=0, rule="fixed")
    assert fixed.choose(100) == 2 and fixed.slice_steps(10**6) is None
    serial = ThreadChooser(threads=1, floor=0, rule="measure")
    assert serial.choose(10**6) == 1 and serial.slice_steps(10**6) is None
    with pytest.raises(ValueError, match="FLAME_SIM_THREAD_RULE"):
        ThreadChooser(threads=2, rule="fastest")
