"""flame_sim: real-time SPH flame simulation after Mabuchi, Fujishiro and Ohno (2011).

The engine (this package minus `node`) needs only numpy and numba.
"""
__version__ = "0.1.0"
