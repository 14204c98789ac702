"""What robots see and feel, computed from the simulation state (numpy + numba, no ROS)."""
