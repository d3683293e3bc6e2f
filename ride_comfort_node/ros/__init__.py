"""The rclpy adapters: the node (`node`, its stamped messages in `stamped`), drive-log playback
over DDS (`play`), the latency probe (`latency`), child-process helpers (`process`), the demo
orchestration (`demo`), and the SUMO co-simulation's live publisher (`sumo_live`) and demo
(`sumo_demo`). Only this package imports rclpy."""
