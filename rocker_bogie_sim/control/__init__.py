"""Control laws without ROS (no rclpy here): the controller node's wheel-speed loops (``wheel``)."""
