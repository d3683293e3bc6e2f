"""``ride-comfort demo LOG``: the node over DDS on a bundled drive log, recording MCAP and Rerun."""

from __future__ import annotations

from ride_comfort_node.ros.demo import demo
from solver.comfort import comfort_label
from solver.pem import METHODS


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the ROS 2 node on a drive log played over DDS "
                                    "(node + play + recording + report; needs rclpy)")
    p.add_argument("log", help="drive log: a .mcap file or a rosbag2 folder")
    p.add_argument("--out", default="out/demo", help="folder for run.mcap, run.rrd, PNGs")
    p.add_argument("--rate", type=float, default=1.0, help="play pace factor")
    p.add_argument("--road", default="A", help="ISO 8608 class")
    p.add_argument("--method", default=METHODS[0], choices=METHODS)
    p.set_defaults(func=run)


def run(args) -> int:
    res = demo(args.log, args.out, rate=args.rate, road_class=args.road, method=args.method)
    print(f"node processed {res.states} states from {args.log} over DDS")
    for seat, v in res.max_a_v.items():
        print(f"  {seat:16s} max a_v {v:.3f} m/s^2 ({comfort_label(v)})")
    print(f"recording {res.recording} (open in Foxglove, or `ride-comfort report`)")
    print(f"rerun view {res.rrd} (open with `rerun {res.rrd}`)")
    for f in res.figures:
        print(f"figure {f}")
    return 0
