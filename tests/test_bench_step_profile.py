"""bench/step_profile.py rebuilds the physical model's compiled loop with a cycle counter read
between its parts: the rebuilt source must be the engine's loop with exactly those reads added,
so that what it times is what the engine runs."""
import inspect
import sys
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import step_profile  # noqa: E402
from flame_sim.engine.models import physical  # noqa: E402


def test_the_timed_loop_is_the_engine_loop_plus_the_counter_reads():
    timed = step_profile.timed_loop_source()
    compile(timed, "timed_physical_loop", "exec")
    engine = textwrap.dedent(inspect.getsource(physical.advance_steps.py_func)).split("\n")
    body = timed.split("def advance_timed(TT, ", 1)[1].split("\n")
    added = [ln for ln in body if "cycles()" in ln or "_first" in ln or "_t0 =" in ln]
    # one read before each anchored part, and the loop-top read that closes the last part
    assert sum("cycles()" in ln for ln in added) == len(step_profile.PARTS) - 1 + 2
    kept = [ln for ln in body[1:] if ln not in added]  # body[0]: the rest of the def line
    start = next(i for i, ln in enumerate(engine) if ln.startswith("def advance_steps("))
    assert kept == [ln for ln in engine[start + 1:]]
