"""sounding_ros: sounding-rocket mission planning.

The physics -- ``env`` (site, Earth, atmosphere, wind, the Environment), ``vehicle``,
``sim`` (kernels, ascent, phases, mission), ``planning`` (compensation, dispersion),
``io`` and ``report`` -- is a plain numpy/scipy library that never imports rclpy;
``ros`` and ``nodes`` are the thin ROS 2 adapters around it, ``app`` the command line
and the main job (``docs/architecture.md``).
"""

__version__ = "0.1.0"
