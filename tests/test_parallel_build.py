"""The two-thread build (FLAME_SIM_THREADS=2) gives what the serial build gives: the chunked
force pass writes every particle's results (numba drops some writes inside prange), and only the
order of the per-chunk sums may differ, by rounding. The two-thread side runs in a child process
with its own numba cache, so the builds do not fight over one."""
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
# one parallel cache per checkout: two clones testing at once wrote one cache and a child died
# loading the other's entry (LLVM ERROR: Symbol not found: get_num_threads)
CHECKOUT = hashlib.sha1(str(Path(__file__).resolve().parents[1]).encode()).hexdigest()[:10]
STEPS = 30


def cloud(seed=3, n=1500, h=0.01):
    """A jittered block of gas with a slab of solid (a wall) and hot, fuelled particles, so that
    every term of both models' passes runs."""
    rng = np.random.default_rng(seed)
    side = round(n ** (1 / 3))
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (g + 0.3 * rng.standard_normal(g.shape)) * 0.5 * h
    T = 300.0 + 900.0 * rng.random(len(x))
    F = rng.random(len(x))
    Y = rng.random(len(x))
    v = 0.1 * rng.standard_normal(x.shape)
    solid = np.where(g[:, 2] == 0, 0, -1).astype(np.int32)  # the bottom layer: a wall
    return x, v, T, F, Y, solid, h


def fused_against_chunks(model, steps=40, resample=True):
    """`model`'s one-region pass (density, dt, forces) against its parts called one chunk at
    a time from here, in the pass's own chunks, with its reductions in chunk order; from one
    state of the merge (two flames: enough particles for many chunks). Returns ({name: (the
    pass's, the chunks')} of the fields and returns, chunks)."""
    import numba
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.models import paper, physical
    from flame_sim.engine.models.paper import (balanced_bounds, pass_chunks, pass_threads,
                                               reduce_chunks)
    from flame_sim.engine.simulation import Simulation
    from flame_sim.engine.step import choose_dt, sort_and_gather
    from flame_sim.engine.threads import ENGINE_THREADS, PARALLEL

    module = paper if model == "paper" else physical
    # the paper's force pass takes its normals flag last; its density pass also returns |v|max
    extra = (resample,) if model == "paper" else ()
    sim = Simulation(load_scene("merge", {"model": model, "particle_spacing_m": 0.002}))
    sim.advance(1.0, max_steps=steps)
    if PARALLEL:  # every thread (the chooser of an earlier run may have left one)
        numba.set_num_threads(ENGINE_THREADS)
    n, f, c = sim.n, sim.fields, sim.coeffs
    chunks = pass_chunks(n, pass_threads())
    h = sim.params.support_radius_m
    saved = [a.copy() for a in f]
    monitor0 = sim.monitor.copy()
    results = []
    for fused in (True, False):
        for a, b in zip(f, saved):
            a[:] = b
        monitor = monitor0.copy()
        g, s = sim.grid, sim.sorted
        layout = sort_and_gather(f, s, g, n, h)
        grid = (g.cell, g.bucket_start, layout, c)
        outputs = (f.rho, f.vol, f.p, f.flame_nbr, f.nbr_count, g.nbr, g.nbr_len)
        if fused:
            out = module.density_dt_force_pass(s, f, n, *grid, resample, *outputs, monitor,
                                               1.0, *extra)
        else:
            bounds = balanced_bounds(s.solid, n, chunks) if chunks > 1 else np.array([0, n])
            dens = reduce_chunks(np.array([np.atleast_1d(module.density_range(
                s, bounds[k], bounds[k + 1], *grid, resample, *outputs))
                for k in range(len(bounds) - 1)]), 2)
            monitor[module.M_RHO_MAX] = dens[0]
            dt, code = choose_dt(c, monitor, 1.0)
            part = np.array([module.force_integrate_range(
                s, f, bounds[k], bounds[k + 1], *grid, dt, resample, g.nbr, g.nbr_len)
                for k in range(len(bounds) - 1)])
            out = (dt, code, *dens[1:], *reduce_chunks(part, 4))
        results.append(({name: a[:n].copy() for name, a in zip(f._fields, f)},
                        np.array(out, dtype=float), monitor))
    (ff, fo, fm), (sf, so, sm) = results
    pairs = {name: (ff[name], sf[name]) for name in ff}
    pairs["returns"] = (fo, so)
    pairs["monitor"] = (fm, sm)
    return pairs, chunks


@pytest.mark.parametrize("model", ["paper", "physical"])
def test_the_one_region_pass_is_its_parts_bit_for_bit(model):
    """Serial build here (the parallel build, over many chunks: in the child of the test
    below)."""
    pairs, _ = fused_against_chunks(model)
    for name, (got, want) in pairs.items():
        assert np.array_equal(got, want), name
    assert np.abs(pairs["acc"][0]).max() > 0 and pairs["returns"][0][0] > 0  # dt, forces


def evaluate_all():
    """Both models' passes on the fixed cloud, and a few steps of the candle in both models."""
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.fixed_cloud import evaluate_passes
    from flame_sim.engine.simulation import Simulation

    x, v, T, F, Y, solid, h = cloud()
    out = {}
    for model in ("paper", "physical"):
        r = evaluate_passes(x, v, T, F, 1e-6, h, mu=1e-4, k_h=1e-4, k_f=1e-6, clamp=False,
                            solid=solid, model=model, Y=Y)
        for key in ("order", "rho", "p", "acc", "normal", "dT", "dF", "dY"):
            out[f"{model}_{key}"] = r[key]
        sim = Simulation(load_scene("candle", {"model": model}))
        sim.advance(1.0, max_steps=STEPS)
        gx, gv, gT, gF, grho = sim.gas_particles()
        # in a fixed order: the candle is symmetric, so gas on its mid-plane sits at y = +-1e-20
        # (rounding), on a cell face: builds that round apart sort it into different cells,
        # and the arrays come back permuted although every particle agrees
        by_place = np.lexsort(np.round(gx, 9).T[::-1])
        gx, gT, gF = gx[by_place], gT[by_place], gF[by_place]
        out[f"{model}_sim_x"], out[f"{model}_sim_T"], out[f"{model}_sim_F"] = gx, gT, gF
        out[f"{model}_sim_time"] = np.array([sim.time, sim.steps])
        out[f"{model}_ledger"] = sim.ledger.copy()
    return out


@pytest.mark.parametrize("layer", ["workqueue", "omp"])
def test_two_threads_equal_one_thread_to_rounding(tmp_path, layer):
    path = tmp_path / "two_threads.npz"
    env = dict(os.environ, FLAME_SIM_THREADS="2", NUMBA_NUM_THREADS="2",
               FLAME_SIM_PARALLEL_MIN="0", NUMBA_THREADING_LAYER=layer,
               NUMBA_CACHE_DIR=str(CACHE / f"flame_sim_test_parallel_t2_{CHECKOUT}"))
    run = subprocess.run([sys.executable, __file__, str(path)], env=env, capture_output=True,
                         text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-2000:]
    assert f"parallel=True threads=2 layer={layer}" in run.stdout
    two = np.load(path)
    one = evaluate_all()
    for key, want in one.items():
        got = two[key]
        assert got.shape == want.shape, key
        assert np.all(np.isfinite(got)), key
        if key.endswith("_order"):
            assert np.array_equal(got, want), key
        elif key.endswith("_sim_time"):
            # the same steps; their dts, set by maxima that the builds round apart (the
            # chunks' sums), agree to rounding
            assert got[1] == want[1], key
            assert abs(got[0] - want[0]) <= 1e-12 * want[0], key
        else:
            scale = max(np.abs(want).max(), 1e-300)
            assert np.abs(got - want).max() <= 1e-9 * scale, key
    # the terms ran: a comparison of zeros would prove nothing
    for model in ("paper", "physical"):
        assert np.abs(one[f"{model}_acc"]).max() > 0
        assert np.abs(one[f"{model}_dT"]).max() > 0
        assert np.abs(one[f"{model}_normal"]).max() > 0
    assert one["physical_ledger"].any()
    # the one-region pass on two threads: its parts' state bit for bit, over many chunks
    for model in ("paper", "physical"):
        fused = json.loads(next(ln for ln in run.stdout.splitlines()
                                if ln.startswith(f'{{"fused": "{model}"')))
        assert fused["chunks"] > 1 and fused["differ"] == [], fused
    # on the real engine (candle, 1 s) the chooser measured both counts and went back and forth;
    # the steps above ran in its 8-step slices, so slicing left the result unchanged too
    chooser = json.loads(next(ln for ln in run.stdout.splitlines()
                              if ln.startswith('{"threads_now')))
    costs = chooser["ns_per_particle_step"]
    assert costs["1"] > 0 and costs["2"] > 0, chooser
    assert chooser["switches"] >= 2, chooser
    assert chooser["best"] in (1, 2), chooser  # which one is load's call (tests of the rule:
    # tests/test_thread_chooser.py)


if __name__ == "__main__":
    import numba

    from flame_sim.engine.threads import ENGINE_THREADS, PARALLEL

    np.savez(sys.argv[1], **evaluate_all())
    for model in ("paper", "physical"):
        pairs, chunks = fused_against_chunks(model)
        print(json.dumps({"fused": model, "chunks": int(chunks), "differ": [
            name for name, (got, want) in pairs.items() if not np.array_equal(got, want)]}))
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    from flame_sim.engine.threads import ThreadChooser

    sim = Simulation(load_scene("candle"))
    sim.thread_chooser = ThreadChooser(floor=0, explore_s=0.02, exploit_s=0.05)
    sim.advance(1.0)
    print(json.dumps({**sim.thread_chooser.summary(), "best": sim.thread_chooser.best}))
    print(f"parallel={PARALLEL} threads={ENGINE_THREADS} "
          f"layer={numba.threading_layer()}")
