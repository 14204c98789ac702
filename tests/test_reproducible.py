"""A run gives the same flame whether its process compiled the engine or loaded it from numba's
cache. With LLVM's fast-math flags it did not: the 2 mm candle's state parted by an ulp at the
first resampling (step 6) and the flames then drifted apart, so a study's figures depended on
whether it found a warm cache. Each side runs in a child process sharing one fresh cache
directory: the first compiles (and fills it), the second loads it."""
import hashlib
import os
import subprocess
import sys

STEPS = 40  # several resamplings (every 5 steps)


def state_digest() -> str:
    """Both models' candle after STEPS steps at 2 mm: a digest of the gas's state."""
    import numpy as np
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    digest = hashlib.sha1()
    for model in ("paper", "physical"):
        sim = Simulation(load_scene("candle", {"model": model, "particle_spacing_m": 0.002}))
        sim.advance(1.0, max_steps=STEPS)
        assert sim.steps == STEPS
        for values in sim.gas_particles():
            digest.update(np.ascontiguousarray(values).tobytes())
    return digest.hexdigest()


def test_a_compiled_and_a_cached_engine_give_the_same_flame(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    digests = []
    for _ in range(2):
        run = subprocess.run([sys.executable, __file__], env=env, capture_output=True,
                             text=True, timeout=900)
        assert run.returncode == 0, run.stderr[-2000:]
        digests.append(run.stdout.split()[-1])
    assert any((tmp_path / "numba_cache").rglob("*.nbc"))  # the second run loaded a cache
    assert digests[0] == digests[1]
    # an edit of any engine source drops the whole cache (a cached caller embeds the callees
    # it inlined from other files): a stamp that no longer matches the sources must leave no
    # cached function behind, in the engine's folder and in models/ alike
    folders = {p.parent.name.split("_")[0] for p in (tmp_path / "numba_cache").rglob("*.nbc")}
    assert {"engine", "models"} <= folders, folders
    (stamp,) = (tmp_path / "numba_cache").glob("*engine_sources.sha256")
    stamp.write_text("the digest of older sources")
    run = subprocess.run([sys.executable, "-c", "import flame_sim.engine"], env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert not list((tmp_path / "numba_cache").rglob("*.nbc"))
    assert stamp.read_text() != "the digest of older sources"


if __name__ == "__main__":
    print(state_digest())
