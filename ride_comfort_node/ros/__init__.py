"""The rclpy adapters: the node (`node`), drive-log playback over DDS (`play`), the latency
probe (`latency`) and the demo orchestration (`demo`). Only this package imports rclpy."""
