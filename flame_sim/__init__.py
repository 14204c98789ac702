"""flame_sim: real-time SPH flame simulation after Mabuchi, Fujishiro and Ohno (2011).

engine/ needs only numpy and numba; sensors/ adds nothing else; io/ holds the recordings and
replay; ros/ is the node (the only part that imports rclpy); cli.py is the headless front end.
"""
__version__ = "0.1.0"
