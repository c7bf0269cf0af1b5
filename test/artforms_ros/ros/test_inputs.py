"""ros.inputs: the JointState filter (order, names, length, NaN, stops) and bad joint_states
rejected while the nodes keep running (hierarchy_testing)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hierarchy_testing import js

from geometry_msgs.msg import Point  # noqa: E402

from artforms_ros.core.contract import DEFAULT_COMMAND_SOURCES  # noqa: E402
from artforms_ros.ros.inputs import JointStateFilter  # noqa: E402


def test_joint_state_filter_reorders_and_rejects():
    f = JointStateFilter(["joint_1", "joint_2", "joint_3"])
    assert f.position(js(["joint_3", "joint_1", "joint_2"], [3, 1, 2])).tolist() == [1, 2, 3]
    assert f.position(js([], [1, 2, 3])).tolist() == [1, 2, 3]   # no names: arm order
    for bad, reason in ((js(["joint_1", "joint_2"], [1, 2]), "wrong_length"),
                        (js(["a", "b", "c"], [1, 2, 3]), "unknown_names"),
                        (js(["joint_1", "joint_1", "joint_2"], [1, 2, 3]), "unknown_names"),
                        (js(["joint_1", "joint_2", "joint_3"], [1, math.nan, 3]), "non_finite"),
                        (js(["joint_1", "joint_2", "joint_3"], [1, math.inf, 3]), "non_finite")):
        with pytest.raises(ValueError):
            f.position(bad)
    assert f.rejected == {"wrong_length": 1, "unknown_names": 2, "non_finite": 2}
    # with the stops: a posture beyond them (by more than the margin) is refused
    g = JointStateFilter(["joint_1", "joint_2"], [0.0, 0.0], [1.0, 1.0], margin=0.1)
    assert g.position(js([], [1.05, -0.05])).tolist() == [1.05, -0.05]
    for bad in ([1.2, 0.5], [0.5, -0.2], [1e308, 0.5]):
        with pytest.raises(ValueError, match="beyond the joint stops"):
            g.position(js([], bad))
    assert g.rejected["out_of_range"] == 3


def test_bad_joint_states_rejected_nodes_keep_running(ros, capfd):
    prim = ros.prim()
    servo = ros.servo(command_sources=[*DEFAULT_COMMAND_SOURCES, "/probe"])   # the probe sends bad commands
    assert ros.spin_until(lambda: prim.theta is not None), "PRIM never got joint_states"
    bad = [js(["joint_1", "joint_2"], [1.0, 2.0]), js(["a", "b", "c"], [1.0, 2.0, 3.0]),
           js(["joint_1", "joint_2", "joint_3"], [math.nan, 2.0, 2.0])]
    assert ros.spin_until(lambda: ros.pub_js.get_subscription_count() > 0 and ros.pub_cmd.get_subscription_count() > 0)
    for m in bad:
        ros.pub_js.publish(m)
        ros.pub_cmd.publish(m)
    ros.pub_js.publish(js(["joint_1", "joint_2", "joint_3"], [1e308, 2.0, 2.0]))   # beyond the stops
    assert ros.spin_until(lambda: all(v >= 1 for v in prim.filter.rejected.values())
                          and all(v >= 1 for v in servo.filter.rejected.values()), 5.0), \
        (prim.filter.rejected, servo.filter.rejected)
    # a command with names in another order is accepted and executed
    q = np.radians([95.0, 125.0, 118.0])
    ros.pub_cmd.publish(js(["joint_3", "joint_1", "joint_2"], [q[2], q[0], q[1]]))
    assert ros.spin_until(lambda: np.allclose(servo.plant.q, q))
    # ... and both nodes still work: PRIM reaches a target through SERVO
    ros.pub_target.publish(Point(x=9.0, y=22.0))
    assert ros.spin_until(lambda: prim.mode == "reached", 15.0), prim.mode
    assert prim.planner.total_steps > 0
    err = capfd.readouterr().err
    assert "joint_states rejected" in err and "joint_command rejected" in err
