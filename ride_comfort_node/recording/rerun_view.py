"""Serve a recorded Rerun view (.rrd written by the node, ``replay --rrd`` or ``demo``) to a
web browser, for machines without the native viewer (a remote host, a container).

The recording's chunks are read with Rerun's own reader (``rerun.chunk.RrdReader``) and sent to
a gRPC server of this process; Rerun's bundled web viewer, served over HTTP, connects to it. The
default layout of :func:`ride_comfort_node.recording.rerun_sink.blueprint` is sent again for the
seats found in the recording.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import rerun as rr
import rerun.chunk as rc

from ride_comfort_node.recording.rerun_sink import blueprint

__all__ = ["RerunViewError", "ServedView", "serve_rrd", "viewer_url"]

_SEAT_ENTITY = re.compile(r"^/ride_comfort/([^/]+)/(a_w|psd)/([^/]+)$")


class RerunViewError(ValueError):
    """The file cannot be served (missing, not an .rrd, no recording in it)."""


@dataclass
class ServedView:
    """A recording being served: keep it alive while the browser looks at it."""

    stream: rr.RecordingStream
    grpc_url: str
    web_url: str


def viewer_url(web_port: int, grpc_url: str) -> str:
    """Address of the web viewer at ``web_port`` showing the gRPC stream ``grpc_url``."""
    return f"http://127.0.0.1:{web_port}/?url={quote(grpc_url, safe='')}"


def _seat_axes(chunks) -> dict[str, list[str]]:
    """seat -> PSD axes, from the entity paths of the recording."""
    seats: dict[str, list[str]] = {}
    for c in chunks:
        m = _SEAT_ENTITY.match(c.entity_path)
        if m:
            axes = seats.setdefault(m.group(1), [])
            if m.group(2) == "psd" and m.group(3) in ("x", "y", "z") and m.group(3) not in axes:
                axes.append(m.group(3))
    return seats


def serve_rrd(path, grpc_port: int = 9876, web_port: int = 9090) -> ServedView:
    """Serve the .rrd at ``path`` over gRPC (``grpc_port``) and the web viewer (``web_port``).

    Raises
    ------
    RerunViewError
        The file is missing or Rerun cannot read a recording from it.
    """
    p = Path(path)
    if not p.is_file():
        raise RerunViewError(f"{p}: no such file")
    try:
        reader = rc.RrdReader(str(p))
        entry = reader.recordings()[0]
        chunks = reader.stream(store=entry).to_chunks()
    except (IndexError, ValueError, OSError, RuntimeError) as exc:
        raise RerunViewError(f"{p}: not a readable Rerun recording ({exc})") from exc
    stream = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id)
    grpc_url = stream.serve_grpc(grpc_port=grpc_port)
    rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=grpc_url)
    seats = _seat_axes(chunks)
    if seats:
        stream.send_blueprint(blueprint(list(seats), seats), make_active=True, make_default=True)
    stream.send_chunks(chunks)
    return ServedView(stream, grpc_url, viewer_url(web_port, grpc_url))
