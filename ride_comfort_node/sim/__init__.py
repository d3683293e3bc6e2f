"""Traffic co-simulation with Eclipse SUMO, ROS-free part.

Modules
-------
sumo      locating SUMO (the PyPI packages ``eclipse-sumo`` and ``libsumo``), running its tools,
          and a libsumo session that steps the simulation and reads each vehicle's state.
scenario  the built-in scenario: a generated grid city (``netgenerate``) with random trips
          (``randomTrips.py``), fixed seed, written as a ``.sumocfg`` that the ``sumo`` binary
          and libsumo run identically.
encode    ``nav_msgs/Odometry`` and ``sensor_msgs/Imu`` CDR for whole traces at once.
fleet     one ROS 2 MCAP drive log per simulated vehicle (``ride-comfort sim sumo --out``).

The live publisher (``ride-comfort sim sumo --live``) is the rclpy adapter in
``ride_comfort_node.ros``; it uses `sumo.Session` and `encode` from here.
"""
