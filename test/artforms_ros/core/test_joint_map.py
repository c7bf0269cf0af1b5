"""JointMap: robot angles <-> the planner's convention, joints matched by name."""

import math

import numpy as np
import pytest

from artforms_ros.core.arm import _fk
from artforms_ros.core.config import make_config
from artforms_ros.core.errors import ConfigError, JointStateError
from artforms_ros.core.joint_map import JointMap, joint_map_from_config


def urdf_fk(q_robot, links):
    """A URDF-style planar chain: zero = straight, counter-clockwise positive, base from +x."""
    phi = np.cumsum(q_robot)
    return float(np.sum(links * np.cos(phi))), float(np.sum(links * np.sin(phi)))


def test_urdf_zero_is_straight_worked_example():
    rng = np.random.default_rng(3)
    cfg = make_config({"joint_offsets_deg": [0.0, 180.0, 180.0]})
    m = joint_map_from_config(cfg, ["shoulder", "elbow", "wrist"])
    links = np.asarray(cfg["linkages"])
    for _ in range(50):
        q_robot = rng.uniform(-math.pi, math.pi, 3)
        # the same physical arm: the planner's fk of the mapped angles is the URDF's fk
        assert np.allclose(_fk(m.to_planner(q_robot), links), urdf_fk(q_robot, links), atol=1e-9)
    home = np.radians(cfg["home_posture_deg"])      # 90/90/90 planner = 90/-90/-90 robot
    assert np.allclose(np.degrees(m.to_robot(home)), [90.0, -90.0, -90.0])
    assert not m.identity and "elbow" in m.describe()


def test_round_trip_vectorised_and_directions():
    m = JointMap(["a", "b", "c", "d"], [1, -1, 1, -1], np.radians([10.0, 180.0, -30.0, 90.0]))
    q = np.random.default_rng(0).uniform(-3, 3, (200, 4))
    assert np.allclose(m.to_robot(m.to_planner(q)), q)
    assert np.allclose(m.to_planner(m.to_robot(q)), q)
    assert np.allclose(m.rate_to_planner(np.ones(4)), [1, -1, 1, -1])
    lo, hi = m.limits_to_robot(np.radians([10.0] * 4), np.radians([210.0] * 4))
    assert np.all(lo < hi)
    assert np.allclose(np.degrees([lo[1], hi[1]]), [-30.0, 170.0])   # direction -1 swaps the stops
    with pytest.raises(JointStateError, match="the arm has 4"):
        m.to_planner(np.zeros(3))


def test_names_matched_by_name_never_by_position():
    m = JointMap(["shoulder", "elbow", "wrist"])
    msg_names = ["wrist", "shoulder", "elbow"]
    vals = np.array([3.0, 1.0, 2.0])
    assert m.reorder(msg_names, vals).tolist() == [1.0, 2.0, 3.0]
    assert m.reorder(msg_names, np.tile(vals, (5, 1))).shape == (5, 3)
    assert m.robot_order(msg_names).tolist() == [2, 0, 1]        # arm order -> controller order
    assert np.array([1.0, 2.0, 3.0])[m.robot_order(msg_names)].tolist() == vals.tolist()
    with pytest.raises(JointStateError) as e:
        m.reorder(["wrist", "shoulder", "gripper"], vals)
    assert "missing ['elbow']" in str(e.value) and "extra ['gripper']" in str(e.value)
    with pytest.raises(JointStateError, match="no joint names"):
        m.reorder([], vals)
    with pytest.raises(JointStateError, match="duplicated"):
        m.reorder(["wrist", "wrist", "elbow"], vals)
    names, pos = JointMap(["a", "b"], None, [0.0, math.pi]).to_message(np.array([0.5, math.pi]))
    assert names == ["a", "b"] and np.allclose(pos, [0.5, 0.0])


def test_invalid_mappings_are_config_errors():
    with pytest.raises(ConfigError, match="distinct"):
        JointMap(["a", "a"])
    with pytest.raises(ConfigError, match=r"\+1 or -1"):
        JointMap(["a", "b"], [1, 2])
    with pytest.raises(ConfigError, match="3 joints"):
        joint_map_from_config(make_config({}), ["a", "b"])
    assert joint_map_from_config(make_config({})).identity


def test_from_messages_matches_each_message_by_name():
    from types import SimpleNamespace as Msg

    m = JointMap(["a", "b", "c"], [1, 1, -1], [0.0, math.pi, 0.0])
    msgs = [Msg(name=["a", "b", "c"], position=[0.1, 0.2, 0.3], velocity=[1.0, 2.0, 3.0]),
            Msg(name=["c", "a", "b"], position=[0.3, 0.1, 0.2], velocity=[3.0, 1.0, 2.0])]
    q = m.from_messages(msgs)
    assert q.shape == (2, 3) and np.allclose(q[0], q[1]) and np.allclose(q[0], [0.1, 0.2 + math.pi, -0.3])
    assert np.allclose(m.from_messages(msgs, "velocity"), [[1.0, 2.0, -3.0]] * 2)
    with pytest.raises(JointStateError, match=r"message 1: .*missing \['b'\]"):
        m.from_messages([msgs[0], Msg(name=["a", "c", "x"], position=[0.0] * 3)])
