"""The ROS 2 node: the only part of flame_sim that imports rclpy."""
