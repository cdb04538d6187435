"""rocker_bogie_sim: planar rocker-bogie rover model, plant and ROS 2 node.

Layers (dependencies run one way): ``ros`` -> ``hal`` -> ``physics``; ``ros`` -> ``control``;
``analysis`` -> ``physics``. Only ``rocker_bogie_sim.ros`` imports rclpy; the nodes' parameters are
in ``params_schema``.
"""

__version__ = "0.1.0"
