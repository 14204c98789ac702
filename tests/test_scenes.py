"""Every scene runs, stays finite and shows its paper figure's behaviour."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import merge_spacing  # noqa: E402
import model_gates  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402


def _series(name, duration, every=0.1, **over):
    sim = Simulation(load_scene(name, over))
    rows = []
    while sim.time < duration - 1e-9:
        sim.advance(every)
        st = sim.statistics()
        x, _, _ = sim.flame_particles()
        assert st["finite"], f"{name}: non-finite state at t={sim.time}"
        rows.append((sim.time, st["flame_particles"], st["flame_height_m"],
                     st["max_temperature_k"], x[:, 0].mean() if len(x) else 0.0, sim))
    return rows


def _window(rows, t0, t1, column):
    return np.array([r[column] for r in rows if t0 <= r[0] <= t1 + 1e-9])


MODELS = ["paper", "physical"]


@pytest.mark.parametrize("model", MODELS)
def test_candle_reaches_a_candle_sized_steady_state(model):
    rows = _series("candle", 3.0, model=model)
    count_a, count_b = _window(rows, 1.0, 2.0, 1).mean(), _window(rows, 2.0, 3.0, 1).mean()
    height_a, height_b = _window(rows, 1.0, 2.0, 2).mean(), _window(rows, 2.0, 3.0, 2).mean()
    assert abs(count_a - count_b) < 0.2 * count_b      # settled
    assert abs(height_a - height_b) < 0.2 * height_b
    assert 0.01 < height_b < 0.06                      # a few centimetres
    peak = np.median(_window(rows, 1.0, 3.0, 3))
    assert 1300 < peak < 2300                          # a real candle peaks near 1670 K


def test_the_physical_candle_is_a_slender_flame_widest_low():
    """What a user sees: a flame at least 2.5 times as tall as wide, widest in its lower half
    (a real candle: about 1 cm wide, 3-5 cm tall). The paper model's is 1.5-1.9 (README)."""
    sim = Simulation(load_scene("candle", {"model": "physical"}))
    sim.advance(1.0)
    heights, widths, low, high = [], [], [], []
    while sim.time < 2.0 - 1e-9:
        sim.advance(0.05)
        x, _, _ = sim.flame_particles()
        base = x[:, 2].min()
        top = np.percentile(x[:, 2], 95)
        heights.append(top - base)
        widths.append(np.percentile(x[:, 0], 95) - np.percentile(x[:, 0], 5))
        mid = 0.5 * (base + top)
        for part, rows in ((x[x[:, 2] < mid], low), (x[x[:, 2] >= mid], high)):
            rows.append(np.percentile(part[:, 0], 90) - np.percentile(part[:, 0], 10)
                        if len(part) > 4 else 0.0)
    height, width = np.mean(heights), np.mean(widths)
    assert 0.02 < height < 0.06 and 0.005 < width < 0.015
    assert height / width > 2.5
    # the typical frame (median): a torn-off puff widens a frame's upper half now and then,
    # and three such frames once pulled the mean of 20 past the lower half's
    assert np.median(low) > np.median(high)


@pytest.mark.parametrize("model", MODELS)
def test_passing_plate_shrinks_the_flame_and_it_recovers(model):
    rows = _series("passing_plate", 4.0, model=model)
    before = _window(rows, 0.8, 1.5, 2).mean()
    during = _window(rows, 1.8, 2.3, 2).min()
    after = _window(rows, 3.2, 4.0, 2).mean()
    assert during < 0.8 * before
    assert after > 0.85 * before


@pytest.mark.parametrize("model", MODELS)
def test_wind_moves_the_flame_downwind_and_shortens_it(model):
    rows = _series("wind", 4.5, model=model)
    calm_x, windy_x = _window(rows, 0.8, 1.5, 4).mean(), _window(rows, 2.0, 3.0, 4).mean()
    # medians: a gust may tear off a puff of flame that flies high for a frame
    calm_h, windy_h = np.median(_window(rows, 0.8, 1.5, 2)), np.median(_window(rows, 2.0, 3.0, 2))
    calm_n, windy_n = _window(rows, 0.8, 1.5, 1).mean(), _window(rows, 2.0, 3.0, 1).mean()
    assert windy_x - calm_x > 0.004                    # leans several mm along +x
    # shorter: the paper model's flame by 6-9 % (0.915 of its calm height on a warm numba
    # cache, 0.941 freshly compiled, whose rounding sends the flicker elsewhere), the physical
    # model's by about 25 %
    assert windy_h < (0.96 if model == "paper" else 0.85) * calm_h
    # and smaller: its heat is blown away (the physical flame, 0.9 cm wide on its solids'
    # true surfaces, keeps 0.85 of its flame particles; 0.8 and less when it was 0.8 cm)
    assert windy_n < (0.8 if model == "paper" else 0.9) * calm_n
    # stands up again: taller than in the wind, and near its calm height (the physical flame's
    # calm window still holds its forming overshoot, 10-20 % above its steady height)
    after_h = np.median(_window(rows, 3.8, 4.5, 2))
    assert after_h > 1.1 * windy_h
    assert after_h > (0.9 if model == "paper" else 0.75) * calm_h


def test_two_flames_merge_into_one_taller_flame():
    """Issue 8's merge gate as a user sees it (bench/model_gates.py's measure: the flame
    particles' light T^4 above mid-height across x, time-averaged), default model at its
    scene's resolution: the light has one peak across the wicks (a broad top: its ripples
    are 1-2 %), and the merged flame stands taller than one candle's: 1.22x here; the test
    asks 1.1x, since a 1 s window's height moves by about 5 % with the rounding of the build,
    and the gate's 1.2x is bench/model_gates.py's to report. Two flames side by side stand
    1.04x (the test below's spacing)."""
    merge = Simulation(load_scene("merge"))
    merge.advance(1.0)
    light, merged_height = model_gates.light_across(merge, 1.0)
    # one candle at the merge's own resolution (the candle scene's default is finer)
    candle = Simulation(load_scene("candle", {"particle_spacing_m":
                                              merge.params.particle_spacing_m}))
    candle.advance(1.0)
    _, single_height = model_gates.light_across(candle, 1.0)
    assert len(model_gates.light_peaks(light)) == 1
    assert merged_height > 1.1 * single_height


def test_a_ripple_on_a_broad_top_is_one_peak_and_a_dip_between_flames_two():
    """The merge measure's peaks (bench/model_gates.light_peaks): maxima a 1-2 % ripple apart
    are one flame's broad top; a 16 % dip (wicks 8 mm apart) or a deep one are two flames."""
    top = np.array([0.0, 0.15, 0.45, 0.76, 0.88, 0.87, 0.95, 1.0, 0.84, 0.44, 0.0])
    assert model_gates.light_peaks(top) == [7]
    for dip in (0.84, 0.5, 0.0):
        two = np.array([0.0, 0.5, 1.0, dip, 0.98, 0.4, 0.0])
        assert model_gates.light_peaks(two) == [2, 4]
    three = np.array([0.0, 1.0, 0.3, 0.9, 0.88, 0.92, 0.2, 0.8, 0.0])
    assert model_gates.light_peaks(three) == [1, 5, 7]


def test_the_merge_measure_sees_two_flames_on_wicks_20_mm_apart():
    """The same measure fails where the flames do not merge: wicks 20 mm apart (the scene's
    first spacing), two 0.8 cm flames with air between them."""
    apart = Simulation(merge_spacing.merge_scene(0.020))
    apart.advance(1.0)
    light, _ = model_gates.light_across(apart, 1.0)
    assert len(model_gates.light_peaks(light)) == 2


@pytest.mark.parametrize("model", ["paper"])
def test_burner_is_burner_sized(model):
    rows = _series("burner", 2.0, every=0.2, model=model)
    height = _window(rows, 1.0, 2.0, 2).mean()
    assert 0.08 < height < 0.6
    sim = rows[-1][-1]
    assert 500 < sim.heat_release_w() < 50_000


@pytest.mark.parametrize("seed", [0, 7])
def test_a_seed_makes_a_run_deterministic(seed):
    over = {}
    runs = []
    for _ in range(2):
        sim = Simulation(load_scene("candle", over), seed=seed)
        sim.advance(0.3)
        runs.append((sim.n, sim.fields.x[:sim.n].copy(), sim.fields.T[:sim.n].copy()))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    np.testing.assert_array_equal(runs[0][2], runs[1][2])


def test_float32_state_gives_the_same_flame_within_noise():
    heights = {}
    for precision in ("float64", "float32"):
        rows = _series("candle", 1.6, precision=precision)
        heights[precision] = np.median(_window(rows, 0.8, 1.6, 2))
        assert rows[-1][-1].fields.x.dtype == np.dtype(precision)
    assert heights["float32"] == pytest.approx(heights["float64"], rel=0.25)
