"""sounding_ros: sounding-rocket mission planning.

The physics (``sounding_ros.env.atmosphere``, ``.wind``, ``.rocket``, ``.flight`` and the
recovery and compensation modules) is a plain numpy/scipy library that never imports
rclpy; ``sounding_ros.nodes`` are the thin ROS 2 adapters around it.
"""

__version__ = "0.1.0"
