"""The flame engine: numpy + numba only, no I/O and no ROS (paper sections 4 and 5)."""
from ._numba_cache import ensure_consistent_cache

ensure_consistent_cache()
