"""run.transport_limit: the bare ping-pong between two processes counts every exchange and stops
its echo process."""

import subprocess

from artforms_ros.run.transport_limit import measure_pingpong


def test_pingpong_counts_every_exchange_and_stops_its_echo_process(tmp_path):
    res = measure_pingpong(300, joints=3, blocks=3, log_dir=tmp_path)
    assert res["pingpong_exchanges"] == 300 and res["pingpong_joints"] == 3
    assert 0 < res["pingpong_exchanges_per_second_min"] <= res["pingpong_exchanges_per_second"] \
        <= res["pingpong_exchanges_per_second_max"]
    assert 0 < res["pingpong_round_trip_median_us"] <= res["pingpong_round_trip_p90_us"]
    log = (tmp_path / "pingpong_echo.log").read_text()
    assert "echoing artforms_ping on artforms_pong" in log, log
    # stopped with the measurement: no echo process of this test is left
    left = subprocess.run(["pgrep", "-f", f"pingpong.*{tmp_path.name}"], capture_output=True, text=True).stdout
    assert not left.strip()
