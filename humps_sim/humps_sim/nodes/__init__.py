"""The pipeline's rclpy nodes: thin wrappers around humps_sim.core."""
