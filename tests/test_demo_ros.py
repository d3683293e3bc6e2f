"""`ride-comfort demo`: the node records a drive log played to it over real DDS (MCAP read back
with rosbags, .rrd with Rerun's reader), and its numbers follow the offline replay."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]
BAGS = Path(__file__).resolve().parents[1] / "bags"


def test_demo_records_what_the_node_computed(tmp_path):
    import rerun.chunk as rc
    from rosbags.highlevel import AnyReader

    from ride_comfort_node.cli import main
    from ride_comfort_node.recording.replay import replay

    log = BAGS / "hard_braking_autoware.mcap"
    assert main(["demo", str(log), "--out", str(tmp_path), "--rate", "4"]) == 0
    off = replay(log)  # same defaults: bundled table, class A, evolutionary
    with AnyReader([tmp_path / "run.mcap"]) as r:
        conns = {c.topic: c for c in r.connections}
        # the inputs as received, every message of the log
        assert conns["/localization/kinematic_state"].msgtype == "nav_msgs/msg/Odometry"
        assert conns["/localization/kinematic_state"].msgcount == off.log.speed.t_s.size
        assert conns["/localization/acceleration"].msgcount == off.log.accel.t_s.size
        total = conns["/ride_comfort/driver_seat/a_w/total"]
        got = np.array([r.deserialize(raw, total.msgtype).data
                        for _, _, raw in r.messages(connections=[total])])
    # one state per speed sample, the same numbers as offline (fusion order tolerance, see
    # test_play_ros)
    np.testing.assert_allclose(got, off.a_v["driver_seat"], rtol=1e-4, atol=1e-9)
    from mcap.reader import make_reader

    with open(tmp_path / "run.mcap", "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    run = meta["ride_comfort"]
    assert run["method"] == "evolutionary" and run["road_class"] == "A"  # the defaults
    assert run["speed_topic"] == "/localization/kinematic_state"
    assert "full_vehicle" in run["table_provenance"] and "ride_comfort.psd" in meta
    reader = rc.RrdReader(tmp_path / "run.rrd")
    paths = {str(c.entity_path) for c in reader.stream().to_chunks()}
    assert any(p.endswith("/ride_comfort/driver_seat/a_w/total") for p in paths), sorted(paths)[:20]
    for f in ("a_w.png", "psd_surface.png"):
        assert (tmp_path / f).read_bytes()[:4] == b"\x89PNG"
