"""cli.ros_cli: the ROS commands of `artforms` (run, playback, check-driver) are registered with their
options."""

import pytest


def test_cli_registers_run_and_playback():
    from artforms_ros.cli.main import build_parser

    p = build_parser()
    a = p.parse_args(["run", "--segments", "5", "--no-record", "--domain-id", "7"])
    assert a.segments == 5 and a.no_record and a.domain_id == 7
    with pytest.raises(SystemExit):
        p.parse_args(["run", "--record", "x", "--no-record"])
    a = p.parse_args(["playback", "b", "--out", "o.npz"])
    assert a.bag == "b" and a.memory is None
    a = p.parse_args(["check-driver", "--namespace", "/arm", "--timeout", "3"])
    assert a.namespace == "/arm" and a.timeout == 3.0
