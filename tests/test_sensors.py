"""Sensor models against closed forms: the pinhole camera, the grey-gas thermal camera, the
colour camera, probes (SPH interpolant, ambient, 1/r^2 flux) and the scenes' sensor set-up."""
import math

import numpy as np
import pytest

from flame_sim.engine.config import SceneError, load_scene, parse_scene
from flame_sim.engine.simulation import Simulation
from flame_sim.sensors.camera import PinholeCamera, look_at, solid_hits
from flame_sim.sensors.colour import ColourCamera
from flame_sim.sensors.probes import Probe, read_probes
from flame_sim.sensors.suite import (CameraSettings, PosedSolid, Schedule, SensorSuite,
                                     Snapshot, default_view)
from flame_sim.sensors.thermal import SIGMA, Radiometry, ThermalCamera

T_AMB = 300.0


def camera(width=81, height=61, hfov=40.0, eye=(0.0, -0.2, 0.0), target=(0.0, 0.0, 0.0)):
    return PinholeCamera.looking_at(width, height, hfov, eye, target)


def lattice_sphere(radius, spacing, centre=(0.0, 0.0, 0.0)):
    k = int(radius / spacing) + 1
    ax = np.arange(-k, k + 1) * spacing
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    return g[np.linalg.norm(g, axis=1) <= radius] + np.asarray(centre)


def lattice_volume(spacing, h):
    """V = m / rho of an interior lattice particle: 1 / sum_j W (as lattice_mass makes it)."""
    reach = int(math.ceil(h / spacing))
    ax = np.arange(-reach, reach + 1) * spacing
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    w = 315 / (64 * math.pi * h ** 9) * np.clip(h * h - (g ** 2).sum(1), 0, None) ** 3
    return 1.0 / w.sum()


def centre_pixel(img):
    return float(img[img.shape[0] // 2, img.shape[1] // 2])


# ------------------------------------------------------------------ camera
def test_camera_intrinsics_and_projection():
    cam = camera(160, 120, 57.0)
    f = 80.0 / math.tan(math.radians(28.5))
    assert np.allclose(cam.K, [[f, 0, 79.5], [0, f, 59.5], [0, 0, 1]])
    assert np.allclose(cam.P[:, :3], cam.K) and np.allclose(cam.P[:, 3], 0)
    # the target lies on the optical axis; +x of the world is to the right, +z up (row down)
    u, v, z = cam.project([[0, 0, 0], [0.01, 0, 0], [0, 0, 0.01]])
    assert np.allclose([u[0], v[0], z[0]], [79.5, 59.5, 0.2])
    assert u[1] > 79.5 and abs(v[1] - 59.5) < 1e-9
    assert v[2] < 59.5 and abs(u[2] - 79.5) < 1e-9
    # a pixel's ray, followed to any depth, projects back onto that pixel
    rays = cam.world_rays()
    for i in (0, 123, 160 * 120 - 1):
        pu, pv, _ = cam.project(np.asarray(cam.position) + 0.37 * rays[i])
        assert np.allclose([pu[0], pv[0]], [i % 160, i // 160], atol=1e-9)
    assert np.allclose(np.linalg.norm(rays, axis=1), 1.0)


def test_look_at_and_bad_poses():
    q = look_at([1, 2, 3], [1, 5, 3])
    cam = PinholeCamera(10, 10, 60, (1, 2, 3), tuple(q))
    assert np.allclose(cam.world_from_optical[:, 2], [0, 1, 0])    # optical z: forward
    assert np.allclose(cam.world_from_optical[:, 1], [0, 0, -1])   # optical y: down
    for bad in [dict(position=(0, math.nan, 0)), dict(orientation_xyzw=(0, 0, 0, 0)),
                dict(width=0), dict(height=5000), dict(hfov_deg=180.0), dict(width=2.5)]:
        args = dict(width=10, height=10, hfov_deg=60, position=(0, 0, 0),
                    orientation_xyzw=(0, 0, 0, 1))
        args.update(bad)
        with pytest.raises(ValueError):
            PinholeCamera(**args)


def test_ray_cast_finds_each_shape_at_its_distance():
    cam = camera(41, 41, 20.0, eye=(0, -1, 0))
    q_tilted = (math.sin(0.3), 0, 0, math.cos(0.3))
    for shape, size, near in (("sphere", (0.1,), 0.9), ("box", (0.2, 0.1, 0.2), 0.95),
                              ("cylinder", (0.05, 0.3), 0.95)):
        hit_t, hit_temp = solid_hits(cam, [(shape, size, 444.0, (0, 0, 0), (0, 0, 0, 1))])
        assert hit_t[20 * 41 + 20] == pytest.approx(near, abs=1e-9)
        assert hit_temp[20 * 41 + 20] == 444.0
        assert np.isinf(hit_t[0])           # the corner ray passes beside it
    hit_t, _ = solid_hits(cam, [("plate", (0.2, 0.2, 0.002), 300.0, (0, 0, 0), q_tilted)])
    assert np.isfinite(hit_t[20 * 41 + 20])


# ------------------------------------------------------------------ thermal camera
@pytest.fixture(scope="module")
def gas_sphere():
    spacing, h = 0.002, 0.004
    x = lattice_sphere(0.02, spacing)
    vol = np.full(len(x), lattice_volume(spacing, h))
    return x, vol, h


def test_thick_isothermal_sphere_images_at_its_temperature(gas_sphere):
    x, vol, h = gas_sphere
    for band in ((8.0, 14.0), None):
        cam = ThermalCamera(camera(), kappa_per_m=1e4, band_um=band)
        img = cam.render(x, np.full(len(x), 900.0), vol, h, ambient_k=T_AMB)
        u, v, _ = cam.camera.project(x)
        assert img.dtype == np.float32 and img.shape == (61, 81)
        inner = img[30 - 5:30 + 6, 40 - 5:40 + 6]
        assert np.allclose(inner, 900.0, atol=0.5), (band, inner.min(), inner.max())
        # where no ray meets the gas: the ambient background
        assert np.allclose(img[:3, :3], T_AMB, atol=0.01)
        assert img.max() <= 900.5


def test_thin_sphere_images_at_the_grey_gas_value(gas_sphere):
    x, vol, h = gas_sphere
    kappa, t_gas = 2.0, 1200.0
    radio = Radiometry((8.0, 14.0))
    cam = ThermalCamera(camera(), kappa_per_m=kappa)
    img = cam.render(x, np.full(len(x), t_gas), vol, h, ambient_k=T_AMB)
    # chord through the centre of a sphere holding the gas's volume: 2 R_eff
    r_eff = (3.0 * vol.sum() / (4.0 * math.pi)) ** (1.0 / 3.0)
    tau = kappa * 2.0 * r_eff
    expected = radio.brightness_temperature(radio.radiance(t_gas) * (1 - math.exp(-tau))
                                            + radio.radiance(T_AMB) * math.exp(-tau))
    got = centre_pixel(img)
    print(f"thin sphere: tau {tau:.3f}, centre {got:.1f} K, grey-gas {float(expected):.1f} K")
    assert abs(got - expected) < 0.01 * (expected - T_AMB)
    assert T_AMB + 50 < got < t_gas - 300          # visibly hot, yet far below the gas


def test_solids_image_at_their_temperature_and_hide_the_gas_behind(gas_sphere):
    x, vol, h = gas_sphere
    t = np.full(len(x), 1500.0)
    near_plate = ("box", (0.1, 0.01, 0.1), 450.0, (0, -0.05, 0), (0, 0, 0, 1))
    far_plate = ("box", (0.3, 0.01, 0.3), 350.0, (0, 0.1, 0), (0, 0, 0, 1))
    cam = ThermalCamera(camera(), kappa_per_m=1e4)
    img = cam.render(x, t, vol, h, [near_plate], ambient_k=T_AMB)
    assert centre_pixel(img) == pytest.approx(450.0, abs=0.05)
    img = cam.render(x[:0], t[:0], vol[:0], h, [far_plate], ambient_k=T_AMB)
    assert centre_pixel(img) == pytest.approx(350.0, abs=0.05)
    img = cam.render(x, t, vol, h, [far_plate], ambient_k=T_AMB)
    assert centre_pixel(img) == pytest.approx(1500.0, abs=0.5)


def test_absorbed_fraction_is_one_minus_exp_at_every_optical_depth():
    from flame_sim.sensors.thermal import SMALL_TAU, absorbed_fraction
    taus = np.concatenate([np.logspace(-14, 2, 400), SMALL_TAU * np.array([0.999, 1, 1.001])])
    for tau in taus:
        exact = -math.expm1(-tau)
        assert abs(absorbed_fraction(tau) - exact) <= 1e-10 * exact, tau


def test_thermal_refuses_bad_settings():
    for kwargs in (dict(kappa_per_m=-1.0), dict(band_um=(14.0, 8.0)),
                   dict(background_k=0.0)):
        with pytest.raises(ValueError):
            ThermalCamera(camera(), **kwargs)


# ------------------------------------------------------------------ colour camera
def test_colour_camera_draws_hot_particles_hides_them_behind_solids_and_blurs():
    cam = ColourCamera(camera(), blur=0.5)
    hot = np.array([[0.0, 0.0, 0.0]])
    img = cam.render(hot, [2500.0], 0.003)
    assert img.shape == (61, 81, 3) and img.dtype == np.uint8
    assert img[30, 40].min() > 100 and img[30, 40, 0] >= img[30, 40, 2]  # warm, bright
    assert img[0, 0].max() == 0                                          # black background
    cam.camera = camera()                     # a new view: no blur from the old one
    wall = ("box", (0.1, 0.01, 0.1), 300.0, (0, -0.05, 0), (0, 0, 0, 1))
    hidden = cam.render(hot, [2500.0], 0.003, [wall])
    cam.camera = camera()
    wall_only = cam.render(hot[:0], [], 0.003, [wall])
    assert np.array_equal(hidden, wall_only) and 60 < hidden[30, 40, 0] < 110  # only the solid
    cam2 = ColourCamera(camera(), blur=0.5)
    first = cam2.render(hot, [2500.0], 0.003)
    after = cam2.render(hot[:0], [], 0.003)          # the flame vanished: half of it remains
    assert 0 < after[30, 40, 0] < first[30, 40, 0]


def test_colour_frames_do_not_leak_into_each_other_beyond_the_blur():
    hot = np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.002]])
    other = np.array([[-0.01, 0.0, -0.005]])
    sharp = ColourCamera(camera(), blur=0.0)
    sharp.render(hot, [2500.0, 1900.0], 0.003)
    again = sharp.render(other, [2200.0], 0.003)       # the last frame's light is gone
    assert np.array_equal(again, ColourCamera(camera(), blur=0.0).render(other, [2200.0], 0.003))
    blurred = ColourCamera(camera(), blur=0.5)
    blurred.render(hot, [2500.0, 1900.0], 0.003)
    empty = ColourCamera(camera(), blur=0.5).render(hot[:0], [], 0.003)
    tail = [blurred.render(hot[:0], [], 0.003) for _ in range(20)]
    assert not np.array_equal(tail[0], empty)          # the flame fades out over frames
    assert np.array_equal(tail[-1], empty)             # and is gone, not a faint residue


def whole_frame_colour(frames, blur, cam_settings):
    """The colour camera's frames with every pixel tone-mapped and blended each frame (no
    boxes): the reference for the camera's work on the flame's box only."""
    from flame_sim.sensors import colour as C
    from flame_sim.sensors.colors import blackbody_rgb, opacity
    from flame_sim.sensors.sprites import (CORE_FRACTION, SOLID_RGB, SPRITE_SCALE,
                                           srgb_to_linear)
    cam = cam_settings
    n = cam.width * cam.height
    light, rgb8 = np.zeros((n, 3)), np.empty((n, 3), np.uint8)
    glows, previous, out = [np.zeros((n, 3)), np.zeros((n, 3))], None, []
    whole = np.array([0, cam.height - 1, 0, cam.width - 1])
    hit_t = np.full(n, np.inf)
    for k, (x, t) in enumerate(frames):
        if len(t):
            t = np.asarray(t)
            w = srgb_to_linear(blackbody_rgb(t)) * opacity(t, T_AMB)[:, None]
            C.splat_sprites(np.ascontiguousarray(cam.to_optical(x)), np.ascontiguousarray(w),
                            SPRITE_SCALE * 0.003, CORE_FRACTION, cam.focal_px,
                            *cam.principal_point, cam.width, cam.height, hit_t, light,
                            whole.copy())
        glow = glows[k % 2]
        C.finish_frame(light, np.zeros(n, np.bool_), SOLID_RGB, C.DEFAULT_EXPOSURE,
                       previous if previous is not None else glow,
                       blur if previous is not None else 0.0, C._SRGB_LUT, glow, rgb8,
                       cam.width, whole, whole.copy())
        previous = glow
        out.append(rgb8.reshape(cam.height, cam.width, 3).copy())
    return out


def test_colour_camera_on_the_flame_box_draws_what_the_whole_frame_would():
    """The camera tone-maps and blends only the box where light, blur or stale glow can be:
    a flame that moves across the view, jumps, vanishes and fades must give the same bytes
    as processing every pixel, frame after frame."""
    rng = np.random.default_rng(3)
    frames = []
    for k in range(24):
        centre = np.array([-0.03 + 0.004 * k, 0.0, 0.01 * math.sin(k)])
        if k == 12:
            centre = np.array([0.04, 0.0, -0.02])          # a jump to the other side
        count = 0 if k in (15, 16, 17) else 12             # gone for three frames
        frames.append((centre + rng.normal(0.0, 0.004, (count, 3)),
                       rng.uniform(1200.0, 2400.0, count)))
    for blur in (0.0, 0.5, 0.9):
        cam = ColourCamera(camera(), blur=blur)
        got = []
        for x, t in frames:
            got.append(cam.render(x, t, 0.003))
            # each glow buffer is zero outside the box the camera keeps for it
            for glow, (v0, v1, u0, u1) in zip(cam._buffers[1:3], cam._boxes[1:3]):
                outside = np.ones((61, 81), bool)
                outside[max(v0, 0):v1 + 1, max(u0, 0):u1 + 1] = False
                assert not glow.reshape(61, 81, 3)[outside].any()
        want = whole_frame_colour(frames, blur, camera())
        assert all(np.array_equal(g, w) for g, w in zip(got, want))
        assert got[10].max() > 100                         # a flame
        assert (got[16].max() > 0) == (blur > 0.0)         # then only its blur


# ------------------------------------------------------------------ probes
def test_fresh_fuel_vapour_gets_the_rest_volume_not_a_blow_up():
    """The physical candle emits fuel vapour with rho 0 (its density comes with the next
    step). A frame that ends right after an emission must not hand the sensors m / 0: the
    side probe, 5 cm from a 60 W candle, reads a few hundred W/m^2, not 1e5."""
    scene = load_scene("candle", {"particle_spacing_m": 0.002})
    assert scene.parameters.model == "physical"
    sim = Simulation(scene)
    suite = SensorSuite(scene)
    rho0 = scene.parameters.rest_density_kg_m3
    fresh = 0
    for _ in range(90):
        sim.advance(1.0 / 30.0)
        rho = sim.gas_particles()[4]
        if not (rho == 0.0).any():
            continue
        fresh += 1
        snap = Snapshot.of(sim)
        assert np.allclose(snap.gas_volume[rho == 0.0], sim.mass / rho0)
        assert snap.gas_volume.max() < 10.0 * sim.mass / rho0
        side = next(r for r in suite.probe_readings(snap) if r.name == "side")
        assert np.linalg.norm(side.heat_flux_w_m2) < 2000.0
    assert fresh > 0   # the case arose (the candle emits most frames)


def test_probe_temperature_is_the_sph_interpolant_and_ambient_far_away():
    rng = np.random.default_rng(3)
    h = 0.006
    x = lattice_sphere(0.02, 0.003) + rng.normal(0, 3e-4, (1, 3))
    x += rng.uniform(-3e-4, 3e-4, x.shape)
    t = 300 + 1200 * np.exp(-(np.linalg.norm(x, axis=1) / 0.01) ** 2)
    vol = rng.uniform(0.9, 1.1, len(x)) * lattice_volume(0.003, h)
    points = np.array([[0, 0, 0], [0.004, -0.002, 0.003], [0.0, 0.019, 0.0], [1.0, 0, 0]])
    temp, shepard, _ = read_probes(points, x, t, vol, h, T_AMB)
    r2 = ((points[:, None, :] - x[None]) ** 2).sum(-1)
    w = 315 / (64 * math.pi * h ** 9) * np.clip(h * h - r2, 0, None) ** 3 * vol[None]
    s = w.sum(1)
    oracle = np.where(s >= 1, (w * t).sum(1) / np.maximum(s, 1e-300),
                      (w * t).sum(1) + (1 - s) * T_AMB)
    assert np.allclose(shepard, s) and np.allclose(temp, oracle, rtol=1e-12)
    assert s[0] > 0.95 and s[1] > 0.95                 # inside: the normalised interpolant
    assert temp[0] > 1300 and 0.0 < s[2] < 1.0          # at the surface: blended
    assert temp[3] == T_AMB and shepard[3] == 0.0       # far from the gas: ambient exactly


def test_heat_flux_of_a_small_hot_sphere_falls_as_inverse_square():
    kappa, t_hot = 5.0, 1500.0
    x = lattice_sphere(0.005, 0.001)
    vol = np.full(len(x), 1e-9)
    power = 4 * kappa * SIGMA * (t_hot ** 4 - T_AMB ** 4) * vol.sum()
    direction = np.array([0.6, 0.0, 0.8])
    points = np.outer([0.1, 0.2, 0.4], direction)
    _, _, flux = read_probes(points, x, np.full(len(x), t_hot), vol, 0.002, T_AMB, kappa)
    mag = np.linalg.norm(flux, axis=1)
    assert np.allclose(flux / mag[:, None], direction, atol=1e-3)       # away from the flame
    assert np.allclose(mag, power / (4 * math.pi * np.array([0.1, 0.2, 0.4]) ** 2), rtol=3e-3)
    assert mag[1] / mag[0] == pytest.approx(0.25, rel=2e-3)
    # gas at ambient radiates nothing net; a probe inside the gas sees a bounded flux
    _, _, cold = read_probes(points, x, np.full(len(x), T_AMB), vol, 0.002, T_AMB, kappa)
    assert np.all(cold == 0.0)
    _, _, inside = read_probes([[0.0, 0.0, 0.0]], x, np.full(len(x), t_hot), vol, 0.002,
                               T_AMB, kappa)
    assert np.linalg.norm(inside) < 0.01 * power / (4 * math.pi * 0.005 ** 2)


def test_attached_probe_moves_and_turns_with_its_solid():
    spec = load_scene("passing_plate").solids[2]
    probe = Probe("on_plate", (0.01, 0.0, 0.004), attach_to="plate")
    body = PosedSolid(spec, (0.1, 0.2, 0.3), (0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)))
    assert np.allclose(probe.world_position({"plate": body}), [0.1, 0.21, 0.304])
    with pytest.raises(ValueError, match="no solid"):
        probe.world_position({})


def test_probe_on_the_passing_plate_follows_the_driven_plate():
    sim = Simulation(load_scene("passing_plate"))
    suite = SensorSuite(sim.scene)
    sim.drive_solid("plate", (0.02, 0.0, 0.015), (0, 0, 0, 1))
    readings = {r.name: r for r in suite.probe_readings(Snapshot.of(sim))}
    assert np.allclose(readings["on_plate"].position, [0.02, 0.0, 0.019])
    assert np.allclose(readings["side"].position, [0.05, 0.0, 0.02])
    assert readings["side"].temperature_k == pytest.approx(300.0)


# ------------------------------------------------------------------ scenes and schedule
def test_scene_probe_schema_refuses_bad_entries():
    base = {"name": "t", "solids": [{"name": "wick", "shape": "sphere", "size": [0.01]}]}
    for probes, match in (([{"name": "a", "position": [0, 0]}], "probes\\[0\\].position"),
                          ([{"name": "a", "position": [0, 0, 0], "attach_to": "x"}],
                           "attach_to: no solid 'x'"),
                          ([{"name": "9a", "position": [0, 0, 0]}], "ROS name"),
                          ([{"name": "a", "position": [0, 0, 0], "colour": 1}], "unknown key"),
                          ([{"name": "a", "position": [0, 0, 0]}] * 2, "unique"),
                          ({"name": "a"}, "expected a list")):
        with pytest.raises(SceneError, match=match):
            parse_scene(dict(base, probes=probes), "t")
    ok = parse_scene(dict(base, probes=[{"name": "p", "position": [0, 0, 0.1],
                                         "attach_to": "wick"}]), "t")
    assert ok.probes[0].attach_to == "wick" and ok.probes[0].position == (0, 0, 0.1)


@pytest.mark.parametrize("name", ["candle", "merge", "passing_plate", "wind", "burner"])
def test_shipped_scenes_have_probes_and_cameras_that_see_the_flame(name):
    scene = load_scene(name)
    assert 1 <= len(scene.probes) <= 3
    suite = SensorSuite(scene)
    sim = Simulation(scene)
    for seconds in (0.4, 2.0):      # the flame forming, and grown to its full height
        sim.advance(seconds - sim.time)
        flame_x, _, _ = sim.flame_particles()
        assert len(flame_x) > 5
        for cam in (suite.thermal.camera, suite.colour.camera):
            u, v, z = cam.project(flame_x)
            inside = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height) & (z > 0)
            assert inside.mean() > 0.95, \
                f"{name} at {seconds} s: only {inside.mean():.0%} of the flame in view"
    eye, target = default_view(scene)
    assert eye[1] < target[1]     # from the side (-y), like the paper's figures


def test_schedule_keeps_each_rate_on_average():
    sched = Schedule({"thermal": 9.0, "colour": 15.0})
    counts = {"thermal": 0, "colour": 0}
    for k in range(301):            # 10 s of 30 Hz frames
        for name in sched.due(k / 30.0):
            counts[name] += 1
    assert abs(counts["thermal"] - 90) <= 1 and abs(counts["colour"] - 150) <= 1
    assert sched.due(0.0) == ["thermal", "colour"]   # the clock went back (a reset)


def test_camera_settings_refused():
    with pytest.raises(ValueError, match="rate"):
        CameraSettings(160, 120, 57.0, 0.0)
    with pytest.raises(ValueError, match="both"):
        CameraSettings(160, 120, 57.0, 9.0, position=(0, 0, 0))
    with pytest.raises(ValueError, match="field of view"):
        CameraSettings(160, 120, 0.1, 9.0)
