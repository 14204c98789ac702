"""ROS 2 launch files, the plain launcher and the demo driver nodes of flame_sim."""
