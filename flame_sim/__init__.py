"""flame_sim: real-time SPH flame simulation after Mabuchi, Fujishiro and Ohno (2011).

The engine (this package minus `node`) needs only numpy and numba.
"""
from ._numba_cache import ensure_consistent_cache

__version__ = "0.1.0"
ensure_consistent_cache()
