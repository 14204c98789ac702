"""Slots of the small arrays the compiled step shares with Python: the coefficient vector (set
from ModelParameters, changeable at run time), the integer counters, the float monitor (clock,
last step's maxima for the time-step limits) and the ledger (the books of heat and fuel, in J
and kg, accumulated over the whole run)."""

# --- coefficient vector (float64) ---
(K_H, K_SPACING, K_MASS, K_RHO0, K_STIFFNESS, K_MU, K_CLAMP, K_TAMB, K_TIGNITE, K_FMIN,
 K_BUO, K_KH, K_KF, K_KRS, K_KCF, K_KPT, K_LAPLACIAN, K_NMIN, K_INTERVAL, K_RESAMPLE,
 K_TAU, K_CFL, K_SAFETY, K_DTMAX, K_DTFIXED, K_LIMIT, K_WX, K_WY, K_WZ, K_SOUND,
 K_POLY6, K_GRAD_POLY6, K_GRAD_SPIKY, K_LAPL_VISC,
 K_CP, K_GRAVITY, K_BURN, K_STOICH, K_HEAT_PER_FUEL, K_TCAP, K_GHOSTS,
 K_LATTICE_HEAT, K_LATTICE_VISC, K_RADIATION, K_TRAVEL, K_ADD_ON_LATTICE, K_PERIOD,
 K_DT_GROWTH, K_CLEARANCE, K_COUNT) = range(50)

# --- counters (int64) ---
(C_N, C_STEPS, C_PENDING, C_PROPOSALS, C_ADDED, C_DELETED, C_BUDGET_HITS, C_REFUSED,
 C_MAX_NBR, C_DT_LIMIT, C_GHOSTS, C_GHOST_PENDING, C_SINCE_RESAMPLE, C_COUNT) = range(14)

# --- monitor (float64): clock and the maxima of the last step ---
# M_TRAVEL: sum of |v|max dt since the last resampling, the farthest any gas may have moved;
# M_SINCE_RESAMPLE: the simulated time since the last resampling
(T_NOW, T_DT, M_VMAX, M_AMAX, M_DIAG_HEAT, M_DIAG_FUEL, M_DIAG_VISC, M_RHO_MAX, M_TMAX,
 M_TRAVEL, M_SINCE_RESAMPLE, M_COUNT) = range(12)

# --- ledger (float64), accumulated since reset ---
(L_HEAT_RELEASED, L_HEAT_FROM_SOLIDS, L_HEAT_DELETED, L_FUEL_INJECTED, L_FUEL_BURNT,
 L_FUEL_DELETED, L_FUEL_FROM_SOLIDS, L_HEAT_RADIATED, L_FUEL_REFUSED, L_COUNT) = range(10)

STATUS_DONE, STATUS_NEED_CAPACITY, STATUS_MAX_STEPS = range(3)
DT_LIMITS = ("acoustic", "force", "viscous", "heat", "fuel", "advective", "max_dt", "fixed",
             "end_of_interval", "growth")
