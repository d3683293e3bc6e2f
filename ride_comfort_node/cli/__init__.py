"""The ``ride-comfort`` command: one sub-command per module of this package.

Each command module exposes ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed namespace and returning an exit code. Only the
commands that need rclpy (``node``, ``play``, ``sim sumo --live``) import it, inside ``func``,
so every other command runs without ROS; ``view`` imports rerun there too (building the parser
imports every command module).
"""

from __future__ import annotations

__all__ = ["COMMANDS", "build_parser", "main"]

import argparse
import importlib
import os
import sys

from ride_comfort_node.cli.checks import check_outputs

COMMANDS = (
    "table", "fe", "analyze", "validate", "node", "play", "replay", "report", "demo", "bench",
    "sim", "fleet", "view", "road", "recover", "fuzz",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ride-comfort",
        description="Ride comfort under non-uniform driving (ISO 8608 roads, ISO 2631-1, PEM).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"ride_comfort_node.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"ride_comfort_node.cli.{name}":
                raise
            continue  # command not built yet
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] and argv[0] in ("node", "replay", "play", "fleet"):
        # their matrix products are small: a second BLAS thread only adds scheduling delay
        # on a busy machine (measured by `bench`); set before numpy is first imported, which
        # building the parser does
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # `node` forwards --ros-args verbatim to rclpy, so parse only what precedes them.
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = build_parser().parse_args(argv)
    args.ros_args = ros_args
    try:
        check_outputs(args)  # before any computation
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as exc:
        print(f"ride-comfort {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
