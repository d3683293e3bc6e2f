"""``ride-comfort sim sumo``: Eclipse SUMO traffic as input, live over ROS 2 or as drive logs.

``--out DIR --vehicles N --duration S``: one ROS 2 MCAP drive log per simulated vehicle
(no ROS needed).
"""

from __future__ import annotations

import argparse
import sys

from ride_comfort_node.sim.fleet import write_fleet
from ride_comfort_node.sim.scenario import ScenarioSettings
from ride_comfort_node.sim.sumo import SumoError

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("sim", help="traffic co-simulation (SUMO): drive logs or live ROS topics",
                       description=__doc__)
    sims = p.add_subparsers(dest="simulator", required=True)
    s = sims.add_parser("sumo", help="Eclipse SUMO (the `sim` extra)", description=__doc__,
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    s.add_argument("--out", required=True, help="write one MCAP drive log per vehicle into this folder")
    s.add_argument("--vehicles", type=int, default=300, help="random trips (vehicles)")
    s.add_argument("--duration", type=float, default=900.0, help="simulated time, s")
    s.add_argument("--depart-window", type=float, default=None,
                   help="trips depart evenly over [0, this) s (default: half the duration)")
    s.add_argument("--seed", type=int, default=1, help="random seed (trips and SUMO)")
    s.add_argument("--grid", type=int, default=6, help="junctions per side of the built-in grid")
    s.add_argument("--spacing", type=float, default=200.0, help="grid street length, m")
    s.add_argument("--net", help="a SUMO network (.net.xml) instead of the built-in grid")
    s.add_argument("--step", type=float, default=0.1, help="simulation step, s")
    s.set_defaults(func=run)


def _settings(args):
    return ScenarioSettings(grid_n=args.grid, spacing_m=args.spacing, vehicles=args.vehicles,
                            duration_s=args.duration, depart_window_s=args.depart_window,
                            step_s=args.step,
                            seed=args.seed).validate()


def run(args) -> int:
    try:
        return _fleet(args)
    except SumoError as exc:
        print(f"ride-comfort sim sumo: error: {exc}", file=sys.stderr)
        return 2


def _fleet(args) -> int:
    from tqdm import tqdm

    settings = _settings(args)
    bar = tqdm(total=settings.duration_s, unit="sim s", disable=not sys.stderr.isatty(),
               bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}<{remaining}]")

    def progress(t_s: float, written: int) -> None:
        bar.n = t_s
        bar.set_postfix(logs=written, refresh=False)
        bar.refresh()

    try:
        res = write_fleet(settings, args.out, net=args.net, progress=progress)
    finally:
        bar.close()
    reasons: dict[str, int] = {}
    for g in res.logs:
        reasons[g.end_reason] = reasons.get(g.end_reason, 0) + 1
    ends = ", ".join(f"{n} {r}" for r, n in sorted(reasons.items()))
    print(f"wrote {len(res.logs)} drive logs ({res.samples} samples, {ends}) to {args.out} "
          f"in {res.wall_s:.1f} s; SUMO {res.sumo_version}, scenario {res.scenario.label}, "
          f"seed {settings.seed}, {res.sim_time_s:g} s simulated")
    if res.not_departed:
        print(f"note: {res.not_departed} trip(s) had not departed by the end of the run "
              "(no log): raise --duration or lower --vehicles")
    return 0
