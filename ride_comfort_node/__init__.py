"""ROS 2 node, drive-log replay, recording sinks and the ``ride-comfort`` command."""
