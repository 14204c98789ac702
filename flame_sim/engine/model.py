"""The one source of truth for the model's parameters: names, SI units, defaults and ranges.

The CLI and scene YAML fill `ModelParameters`; the ROS node declares its parameters from it.
Each field carries metadata (unit, description, allowed range) so every front end validates
the same way, and a bad value is refused with a reason before anything changes.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field


class ParameterError(ValueError):
    """A parameter value was refused; the message names the key and the reason."""


def _p(default, unit, description, lo=None, hi=None, choices=None, runtime=True):
    return field(default=default, metadata={
        "unit": unit, "description": description, "min": lo, "max": hi,
        "choices": choices, "runtime": runtime})


LAPLACIANS = ("mueller", "brookshaw")
PRECISIONS = ("float64", "float32")
MODELS = ("physical", "paper")
SOLID_SAMPLINGS = ("lattice", "surface")


@dataclass(frozen=True)
class ModelParameters:
    """Every coefficient of MODEL.md, in SI. The field defaults are the paper model's candle
    calibration (README); `for_model('physical')` gives the physical model's (MODEL_DEFAULTS).
    Scenes, the CLI and the node run DEFAULT_MODEL unless told otherwise."""

    # --- which model (engine/models/): fixed for a run ---
    model: str = _p("paper", "", "'physical' (conservative, heat release as input, bounded "
                    "temperature, ghost air; the default of scenes) or 'paper' (the paper's "
                    "model as published)", choices=MODELS, runtime=False)
    # --- resolution (fixed for a run: changing it needs a reset) ---
    particle_spacing_m: float = _p(0.003, "m", "particle spacing d (one particle diameter)",
                                   1e-4, 1.0, runtime=False)
    smoothing_ratio: float = _p(2.0, "1", "support radius h over spacing d", 1.2, 4.0,
                                runtime=False)
    rest_density_kg_m3: float = _p(1.18, "kg/m^3", "SPH rest density rho_0 (ambient air)",
                                   1e-3, 1e4, runtime=False)
    precision: str = _p("float64", "", "floating point type of the particle state",
                        choices=PRECISIONS, runtime=False)
    solid_sampling: str = _p("lattice", "", "how a solid becomes particles: 'lattice' (the "
                             "first version's cubic lattice centred on the shape, whose outer "
                             "layer lies up to a spacing inside it) or 'surface' (the outer "
                             "layer on the true surface at every spacing: the physical model's; "
                             "engine/surface_sampling.py)", choices=SOLID_SAMPLINGS,
                             runtime=False)
    # --- base SPH (MODEL.md 1) ---
    sound_speed_m_s: float = _p(4.0, "m/s", "numerical sound speed c; stiffness k = c^2",
                                0.05, 1000.0)
    kinematic_viscosity_m2_s: float = _p(5e-4, "m^2/s", "viscosity nu = mu / rho_0", 0.0, 10.0)
    clamp_negative_pressure: bool = _p(True, "", "p = max(0, k (rho - rho_0)) against tensile "
                                       "clumping at a free surface (both models: the ghost "
                                       "shell is built a spacing away from the gas, so its "
                                       "interface is slightly rarefied)")
    # --- flame extension (MODEL.md 2, paper 4.3-4.7) ---
    ambient_temperature_k: float = _p(300.0, "K", "T_amb of buoyancy and of new particles",
                                      1.0, 2000.0)
    ignition_temperature_k: float = _p(600.0, "K", "flame particle test: T > T_ignite",
                                       1.0, 1e5)
    min_flame_fuel: float = _p(0.05, "1", "flame particle test: F > F_min (physical model "
                               "0.005: its fuel burns where it meets air, so less of it is "
                               "left to show)", 0.0, 1e3)
    buoyancy_k_buo: float = _p(0.012, "m/s^2/K", "k_buo: buoyant acceleration per kelvin "
                               "above T_amb (paper 4.4, read as an acceleration)", 0.0, 10.0)
    heat_diffusivity_k_h: float = _p(3.0e-4, "m^2/s", "k_h of heat diffusion (paper 4.5)",
                                     0.0, 10.0)
    fuel_diffusivity_k_f: float = _p(8.0e-7, "m^2/s/K", "k_f of fuel diffusion, times the pair "
                                     "temperature (paper 4.6)", 0.0, 1.0)
    reaction_rate_k_rs: float = _p(0.03, "1/(K s)", "k_rs: S = k_rs T F (paper 4.7)", 0.0, 100.0)
    fuel_consumption_k_cf: float = _p(1.0, "1", "k_cf: dF/dt = -k_cf S", 0.0, 1e3)
    heat_production_k_pt: float = _p(3600.0, "K", "k_pt: dT/dt = k_pt S", 0.0, 1e6)
    laplacian: str = _p("mueller", "", "Laplacian of the diffusions: 'mueller' (the paper's "
                        "viscosity-kernel Laplacian) or 'brookshaw' (Brookshaw 1985)",
                        choices=LAPLACIANS)
    gas_heat_capacity_j_kg_k: float = _p(1200.0, "J/(kg K)", "c_p of the flame gas: the heat "
                                         "books and Q (physical model: 1350, the mean c_p of "
                                         "the products up to 2,300 K)", 1.0, 1e5)
    # --- the physical model (engine/models/physical.py) ---
    gravity_m_s2: float = _p(9.81, "m/s^2", "g of Archimedes buoyancy g (1 - T_amb/T)",
                             0.0, 100.0)
    heat_of_combustion_j_kg: float = _p(43.0e6, "J/kg", "heat released per kg of fuel "
                                        "(paraffin: 43 MJ/kg, REFERENCE_DATA.md)", 1e3, 1e9)
    stoichiometric_air_fuel_ratio: float = _p(15.0, "1", "kg of air that burns 1 kg of fuel "
                                              "(paraffin about 15)", 0.1, 100.0)
    burning_rate_k_b: float = _p(300.0, "1/s", "k_b of dF/dt = -k_b F Y where T > T_ignite "
                                 "(fuel meets air)", 0.0, 1e7)
    adiabatic_flame_temperature_k: float = _p(2250.0, "K", "ceiling of the gas temperature "
                                              "(paraffin in air about 2,250 K)", 300.0, 5000.0)
    radiation_absorption_per_m: float = _p(5.0, "1/m", "kappa_P of the optically thin "
                                           "radiative loss 4 sigma kappa (T^4 - T_amb^4) "
                                           "of the products (physical model; the thermal "
                                           "camera's kappa)",
                                           0.0, 1e3)
    ghost_air_enabled: bool = _p(True, "", "a shell of ghost air around the gas (physical "
                                 "model): the ambient that pushes back")
    # --- resampling (paper 5.2) ---
    resampling_enabled: bool = _p(True, "", "add and delete particles around the flame (paper "
                                  "5.2); off keeps a fixed set of particles, for studies")
    resample_interval_steps: int = _p(5, "steps", "resample every N steps (unless "
                                      "resample_period_s is set)", 1, 1000)
    resample_period_s: float = _p(0.0, "s", "physical model: resample every this much "
                                  "simulated time instead of every N steps, so that the "
                                  "flame does not change with the step (0: by steps; "
                                  "3.5 ms in the physical model, README 'Time step')",
                                  0.0, 1.0)
    resample_travel_h: float = _p(0.0, "h", "physical model: resample sooner, once the fastest "
                                  "gas may have moved this many support radii h since the "
                                  "last resampling (0, the default: by the period or the steps "
                                  "only; 1 with additions_on_lattice)", 0.0, 100.0)
    additions_on_lattice: bool = _p(False, "", "physical model: each resampling addition "
                                    "takes the nearest free site of the ghost-air lattice (no "
                                    "gas within a spacing) instead of the paper's point one "
                                    "spacing out, so it adds no compression and the step "
                                    "grows 3x; off by default: the flame height then no "
                                    "longer converges (README, 'Time step')")
    addition_clearance: float = _p(0.6, "d", "an addition is dropped if a gas or solid "
                                   "particle, or an earlier addition, is closer than this many "
                                   "spacings (paper model: the first version's 0.6, read where "
                                   "the particles were before the step; physical model: 0.8, "
                                   "where the step left them, bench/compression.py)",
                                   0.1, 2.0)
    min_neighbors: int = _p(20, "1", "N_min: flame particles with fewer neighbours get a new "
                            "particle along their outward normal", 1, 200)
    max_particles: int = _p(20000, "1", "particle budget; additions never exceed it", 16,
                            50_000_000)
    # --- wind (ambient air the gas relaxes toward) ---
    wind_relaxation_time_s: float = _p(0.25, "s", "tau: dv/dt = (v_wind - v) / tau (drag of the "
                                       "unsimulated ambient air; 0 disables)", 0.0, 1e4)
    # --- time stepping ---
    # 0.6, not the textbook 0.4: the stability map holds to 5-10x the adaptive dt and the
    # Pareto study finds no accuracy cost up to 0.7 (docs/STUDIES.md, sections 3 and 4)
    # The ranges keep the adaptive step inside what the stability map found safe (up to about
    # 5x the CFL-0.4 step at fine spacings): at most 0.8 x 2 = 4x. fixed_dt_s is the way past.
    cfl_number: float = _p(0.6, "1", "acoustic CFL: dt <= C h / (c + |v|max)", 0.01, 0.8)
    dt_safety: float = _p(1.0, "1", "multiplies every stability limit of the adaptive dt",
                          0.01, 2.0)
    dt_growth: float = _p(1.25, "1", "largest growth of the adaptive dt from one step to the "
                          "next (its limits read the last step's maxima); 2 in the physical "
                          "model, whose resampling goes by time (README 'Time step')", 1.01,
                          10.0)
    max_dt_s: float = _p(0.004, "s", "upper bound of the adaptive dt", 1e-7, 1.0)
    fixed_dt_s: float = _p(0.0, "s", "fixed dt for studies; 0 = adaptive", 0.0, 1.0)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            check_value(f.name, getattr(self, f.name))
        if self.fuel_consumption_k_cf <= 0 and self.reaction_rate_k_rs > 0:
            raise ParameterError("fuel_consumption_k_cf: must be > 0 while the reaction is on")

    @property
    def support_radius_m(self) -> float:
        return self.particle_spacing_m * self.smoothing_ratio

    @classmethod
    def for_model(cls, model: str = "paper", **values) -> "ModelParameters":
        """The defaults of `model` (MODEL_DEFAULTS over the field defaults), then `values`."""
        if model not in MODEL_DEFAULTS:
            raise ParameterError(f"model: must be one of {list(MODELS)}, got {model!r}")
        return cls(**{**MODEL_DEFAULTS[model], "model": model, **values})

    def replace(self, **changes) -> "ModelParameters":
        """A validated copy; an unknown key or bad value raises ParameterError naming it."""
        for key in changes:
            if key not in FIELDS:
                raise ParameterError(f"{key}: unknown parameter")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


FIELDS = {f.name: f for f in dataclasses.fields(ModelParameters)}

# Per-model defaults over the field defaults: the paper model keeps the first version's
# calibration (its numbers unchanged; the dataclass's own), the physical model differs here.
MODEL_DEFAULTS = {
    "paper": {},
    # the diffusivities are a hot gas's rho D over rho_0 (README, "Transport"): what a flame's
    # mixing needs from a model whose gas has the ambient density everywhere
    "physical": {"gas_heat_capacity_j_kg_k": 1350.0, "min_flame_fuel": 0.005,
                 # the wick and the wax the same size at every spacing, and no slot between
                 # them for gas to be trapped in (engine/surface_sampling.py)
                 "solid_sampling": "surface",
                 "heat_diffusivity_k_h": 5.0e-5, "fuel_diffusivity_k_f": 2.0e-8,
                 "kinematic_viscosity_m2_s": 1e-4,
                 # the resampling's cadence in time: by steps, a shorter step resampled more
                 # often and made the flame shorter (bench/time_step_error.py); 3.5 ms is
                 # what 5 steps were at the scenes' 1.5 mm
                 "resample_period_s": 0.0035,
                 # with the cadence in time, the step may regrow faster after the additions'
                 # compression without changing the flame (bench/time_step_error.py)
                 "dt_growth": 2.0,
                 # 0.6 d left gas compressed after most resamplings, holding the step to the
                 # acoustic limit; from 0.8 d that is nearly gone (bench/compression.py)
                 "addition_clearance": 0.8},
}
# issue 8: the physical model is the default; `model: paper` keeps the paper's as published
DEFAULT_MODEL = "physical"


def check_value(name: str, value):
    """Validate one parameter against its declared type and range; raise ParameterError."""
    if name not in FIELDS:
        raise ParameterError(f"{name}: unknown parameter")
    f = FIELDS[name]
    meta = f.metadata
    kind = type(f.default)
    if kind is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{name}: expected true/false, got {value!r}")
        return
    if kind is str:
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ParameterError(f"{name}: must be one of {list(meta['choices'])}, got {value!r}")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name}: expected a number, got {value!r}")
    if kind is int and int(value) != value:
        raise ParameterError(f"{name}: expected an integer, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{name}: must be finite, got {value!r}")
    lo, hi = meta["min"], meta["max"]
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ParameterError(f"{name}: {value!r} is outside [{lo}, {hi}] {meta['unit']}")


def coerce(name: str, value):
    """Turn a YAML/CLI value into the field's type (int 5 for a float field is fine)."""
    if name not in FIELDS:
        raise ParameterError(f"{name}: unknown parameter")
    kind = type(FIELDS[name].default)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    check_value(name, value)
    return value
