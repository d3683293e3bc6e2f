"""``ride-comfort view RUN.rrd``: show a recorded Rerun view in a web browser (Rerun's web viewer,
served by this process), e.g. on a remote or headless machine; Ctrl-C stops serving."""

from __future__ import annotations

import argparse
import time

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("view", help="serve a recorded .rrd to a web browser", description=__doc__)
    p.add_argument("recording", help=".rrd written by the node, `replay --rrd` or `demo`")
    p.add_argument("--web-port", type=int, default=9090, help="HTTP port of the web viewer (default 9090)")
    p.add_argument("--grpc-port", type=int, default=9876, help="gRPC port of the data (default 9876)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: rerun_view imports rerun (~0.6 s), which every other command would pay when the
    # parser imports this module
    from ride_comfort_node.recording.rerun_view import serve_rrd

    view = serve_rrd(args.recording, grpc_port=args.grpc_port, web_port=args.web_port)
    print(f"open {view.web_url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        return 0
