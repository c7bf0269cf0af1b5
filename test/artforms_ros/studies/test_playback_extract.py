"""playback.extract_motion + cut_unit_steps on synthetic bags of a 3-link planar arm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from artforms_ros import bags
from artforms_ros.core.arm import _fk
from artforms_ros.core.errors import BagError
from artforms_ros.studies.playback import cut_all_unit_steps, cut_unit_steps, extract_motion

LINKS = np.array([4.0, 3.0, 2.0])
NAMES = ["shoulder", "elbow", "wrist"]
TH0 = np.radians([60.0, 150.0, 160.0])
TH1 = np.radians([120.0, 110.0, 130.0])
RATE = 100.0  # Hz
DT_NS = int(1e9 / RATE)


def _path(n: int, th0=TH0, th1=TH1) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return th0 + s * (th1 - th0)


def _hand(theta: np.ndarray) -> np.ndarray:
    return np.array([_fk(th, LINKS) for th in theta])


def _write(path: Path, theta: np.ndarray, t_ns: np.ndarray, *, hand=True, hand_offset_ns=3_000_000,
           names=NAMES, topics_prefix="", extra=None) -> Path:
    topics = {f"{topics_prefix}joint_states": ("sensor_msgs/msg/JointState", "sensor_data")}
    if hand:
        topics[f"{topics_prefix}hand_position"] = ("geometry_msgs/msg/Point", "sensor_data")
    h = _hand(theta)
    events = []
    for th, t, hp in zip(theta, t_ns, h):
        events.append((int(t), f"{topics_prefix}joint_states", bags.joint_state(names, th, stamp_ns=int(t))))
        if hand:
            events.append((int(t) + hand_offset_ns, f"{topics_prefix}hand_position", bags.point(hp[0], hp[1])))
    events += list(extra or [])
    events.sort(key=lambda e: e[0])
    with bags.BagWriter(path, topics) as w:
        for t, topic, msg in events:
            w.write_msg(topic, t, msg)
    return path


def _check_steps(tb, hb, ta, ha, step=1.0):
    assert tb.shape[0] > 0
    lengths = np.linalg.norm(ha - hb, axis=1)
    np.testing.assert_allclose(lengths, step, atol=1e-9)
    # consecutive: each step starts where the previous ended
    np.testing.assert_array_equal(ta[:-1], tb[1:])
    np.testing.assert_array_equal(ha[:-1], hb[1:])
    # hands agree with the kinematics of the cut postures (interpolation error is 2nd order)
    np.testing.assert_allclose(_hand(ta), ha, atol=2e-3)
    np.testing.assert_allclose(_hand(tb), hb, atol=2e-3)


def test_unit_steps_along_known_joint_path(tmp_path: Path):
    n = 301
    theta = _path(n)
    t = 1_000_000_000 + DT_NS * np.arange(n)
    bag = _write(tmp_path / "arm", theta, t)
    stretches = extract_motion(bag, joint_names=NAMES)
    assert len(stretches) == 1
    (s,) = stretches
    assert len(s) == n and s.joint_names == tuple(NAMES)
    np.testing.assert_allclose(s.theta, theta)
    np.testing.assert_allclose(s.hand, _hand(theta))
    np.testing.assert_array_equal(s.t_ns, t)
    assert stretches.stats.accepted == n and stretches.stats.rejected == 0

    tb, hb, ta, ha = cut_unit_steps(s, step_length=1.0)
    _check_steps(tb, hb, ta, ha)
    # in order along the path: postures move monotonically from TH0 to TH1
    d = TH1 - TH0
    prog = (np.vstack([tb[:1], ta]) - TH0) @ d / (d @ d)
    assert np.all(np.diff(prog) > 0) and prog[0] == 0.0 and prog[-1] <= 1.0
    # as many steps as fit: arc length / step minus the chord shortening, and no more
    h = _hand(theta)
    arc = np.sum(np.linalg.norm(np.diff(h, axis=0), axis=1))
    assert int(arc) - 1 <= tb.shape[0] <= int(arc)
    # a remaining tail shorter than one step is left over
    assert np.linalg.norm(h[-1] - ha[-1]) < 1.0 + 1e-9

    # without interpolation every step ends on a recorded sample, length in [1, 1 + spacing)
    tb2, hb2, ta2, ha2 = cut_unit_steps(s, step_length=1.0, interpolate=False)
    l2 = np.linalg.norm(ha2 - hb2, axis=1)
    spacing = np.max(np.linalg.norm(np.diff(h, axis=0), axis=1))
    assert np.all(l2 >= 1.0) and np.all(l2 < 1.0 + spacing)
    assert all(any(np.array_equal(x, y) for y in theta) for x in ta2)

    # half steps: twice as many, still exact
    tb3, hb3, ta3, ha3 = cut_unit_steps(s, step_length=0.5)
    _check_steps(tb3, hb3, ta3, ha3, step=0.5)
    assert abs(tb3.shape[0] - 2 * tb.shape[0]) <= 2


def test_coarse_samples_give_several_steps_per_segment(tmp_path: Path):
    theta = _path(4)  # hand moves several lu between samples
    bag = _write(tmp_path / "coarse", theta, 10 * DT_NS * np.arange(4))
    (s,) = extract_motion(bag)
    tb, hb, ta, ha = cut_unit_steps(s)
    np.testing.assert_allclose(np.linalg.norm(ha - hb, axis=1), 1.0, atol=1e-9)
    assert tb.shape[0] > 3


def test_real_arm_bag_only_joint_states_and_hand(tmp_path: Path):
    """A bag from someone else's writer, absolute topic names, joints in another order, no
    other topics: still works (rosbags' writer, no CRCs, no metadata of ours)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    store = bags.typestore()
    n = 200
    theta = _path(n)
    h = _hand(theta)
    order = [2, 0, 1]  # the driver publishes wrist, shoulder, elbow
    with Writer(tmp_path / "real", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        ch = w.add_connection("/hand_position", "geometry_msgs/msg/Point", typestore=store)
        for i in range(n):
            t = 5_000_000_000 + i * DT_NS
            w.write(cj, t, bags.serialize(bags.joint_state([NAMES[k] for k in order], theta[i, order],
                                                           velocity=np.zeros(3), effort=np.zeros(3))))
            w.write(ch, t + 1_000_000, bags.serialize(bags.point(*h[i])))
    stretches = extract_motion(tmp_path / "real", joint_names=NAMES)
    assert len(stretches) == 1
    np.testing.assert_allclose(stretches[0].theta, theta)
    _check_steps(*cut_unit_steps(stretches[0]))


def test_no_hand_topic_leaves_hand_none_and_fk_fills_it(tmp_path: Path):
    n = 150
    theta = _path(n)
    bag = _write(tmp_path / "nohand", theta, DT_NS * np.arange(n), hand=False, topics_prefix="/arm1/")
    stretches = extract_motion(bag)  # 'joint_states' matches '/arm1/joint_states'
    (s,) = stretches
    assert s.hand is None and stretches.stats.notes
    with pytest.raises(BagError, match="links"):
        cut_unit_steps(s)
    _check_steps(*cut_unit_steps(s, links=LINKS))


def test_wrong_messages_are_skipped_and_counted(tmp_path: Path):
    n = 100
    theta = _path(n)
    t = DT_NS * np.arange(n)
    extra = []
    for k in range(7):  # too short
        extra.append((int(t[10 + k]) + 1000, "joint_states", bags.joint_state(NAMES[:2], [0.1, 0.2])))
    for k in range(3):  # unknown name
        extra.append((int(t[40 + k]) + 1000, "joint_states", bags.joint_state(["shoulder", "elbow", "gripper"],
                                                                              [9.0, 9.0, 9.0])))
    for k in range(2):  # name/position mismatch
        extra.append((int(t[60 + k]) + 1000, "joint_states", bags.joint_state(NAMES, [1.0, 2.0])))
    extra.append((int(t[70]) + 1000, "joint_states", bags.joint_state(NAMES, [np.nan, 1.0, 1.0])))
    # a reordered but valid message is kept, in the right order
    extra.append((int(t[80]) + 2000, "joint_states", bags.joint_state(NAMES[::-1], theta[80, ::-1])))
    bag = _write(tmp_path / "dirty", theta, t, extra=extra)
    stretches = extract_motion(bag, joint_names=NAMES)
    st = stretches.stats
    assert st.joint_states == n + 7 + 3 + 2 + 1 + 1
    assert st.wrong_length == 9 and st.unknown_names == 3 and st.non_finite == 1 and st.rejected == 13
    assert st.accepted == n + 1
    (s,) = stretches
    assert s.theta.shape == (n + 1, 3)
    np.testing.assert_allclose(s.theta[81], theta[80])  # the reordered one, right after sample 80
    assert np.all(np.isfinite(s.theta)) and np.all(np.abs(s.theta) < 4.0)
    _check_steps(*cut_unit_steps(s))

    # the same bag without joint_names: the first message's names fix the order
    st2 = extract_motion(bag).stats
    assert st2.rejected == 13


def test_gaps_and_jumps_split_stretches(tmp_path: Path):
    a = _path(120)
    b = _path(80, TH1, TH0)                    # after a 2 s pause, back again
    c = _path(60, TH0 + 1.0, TH1 + 1.0)        # then a teleport (reset) without a pause
    t_a = DT_NS * np.arange(120)
    t_b = t_a[-1] + 2_000_000_000 + DT_NS * np.arange(80)
    t_c = t_b[-1] + DT_NS * (1 + np.arange(60))
    bag = _write(tmp_path / "pieces", np.vstack([a, b, c]), np.concatenate([t_a, t_b, t_c]))
    stretches = extract_motion(bag, max_gap_s=0.5, max_joint_jump=0.5)
    assert [len(s) for s in stretches] == [120, 80, 60]
    assert stretches.stats.gaps == 1 and stretches.stats.jumps == 1
    tb, hb, ta, ha = cut_all_unit_steps(stretches)
    np.testing.assert_allclose(np.linalg.norm(ha - hb, axis=1), 1.0, atol=1e-9)
    # no step spans two stretches: every step's hands lie near its own stretch's path
    per = [cut_unit_steps(s)[0].shape[0] for s in stretches]
    assert tb.shape[0] == sum(per)
    assert extract_motion(bag, max_gap_s=5.0, max_joint_jump=None).__len__() == 1


def test_hand_matching_tolerance(tmp_path: Path):
    n = 50
    theta = _path(n)
    bag = _write(tmp_path / "late", theta, DT_NS * np.arange(n), hand_offset_ns=30_000_000)
    st = extract_motion(bag, match_tolerance_s=0.004)
    # 30 ms late hand samples: with a 4 ms tolerance the first 3 samples have no hand sample near
    # them; from then on each joint sample finds the hand sample of 3 samples earlier within 0 ms
    assert st.stats.unmatched == 3
    ok = extract_motion(bag, match_tolerance_s=0.05)
    assert ok.stats.unmatched == 0


def test_missing_joint_states_topic(tmp_path: Path):
    with bags.BagWriter(tmp_path / "x", {"target": ("geometry_msgs/msg/Point", "latched")}) as w:
        w.write_msg("target", 1, bags.point(1, 1))
    with pytest.raises(BagError, match="joint_states"):
        extract_motion(tmp_path / "x")
    with pytest.raises(BagError, match="does not exist"):
        extract_motion(tmp_path / "absent")
