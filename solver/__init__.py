"""Ride comfort under non-uniform driving: roads, weightings, FRF tables, transient PSD.

Pure numpy/scipy; never imports ROS.
"""

__version__ = "0.1.0"
