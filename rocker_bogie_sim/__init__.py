"""rocker_bogie_sim: planar rocker-bogie rover model, plant and ROS 2 node.

Layers (dependencies run one way): ``ros`` -> ``hal`` -> ``physics``; ``ros`` -> ``control``;
``analysis`` -> ``physics``. Only ``rocker_bogie_sim.ros`` imports rclpy; the nodes' parameters are
in ``params_schema``.

Importing the package sets ``OPENBLAS_NUM_THREADS=1`` unless it is set (before numpy loads OpenBLAS): the
matrices here are at most 46 x 46, too small for threads, and OpenBLAS's idle threads spin on the other
cores, which cost the spatial offline runs 8 % on a 2-core machine (docs/benchmarks.md).
"""

import os as _os

_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
