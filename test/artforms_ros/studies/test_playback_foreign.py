"""Playback of bags this package did not write: rosbags-written MCAP and sqlite3 bags with the
joints in another order (and extra joints), PointStamped / PoseStamped hands, two namespaced arms
in one bag, joint names that do not fit, idle time, a joints-only bag; and the CLI flags."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from artforms_ros import bags
from artforms_ros.core.config import load_config
from artforms_ros.core.paths import config_file
from artforms_ros.studies.playback import extract_motion, train_from_bag

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / "bags" / "sample_3joint_chained"
ARM = ["joint_1", "joint_2", "joint_3"]


@pytest.fixture(scope="module")
def cfg():
    return load_config(config_file("seed_3joint_chained.yaml"))


@pytest.fixture(scope="module")
def motion():
    """The sample run's joint_states (arm order) and hand positions, with their log times."""
    js = [(t, np.asarray(m.position)) for _, t, m in bags.read_messages(SAMPLE, ["joint_states"])]
    hand = [(t, (m.x, m.y)) for _, t, m in bags.read_messages(SAMPLE, ["hand_position"])]
    assert all(list(m.name) == ARM for _, _, m in bags.read_messages(SAMPLE, ["joint_states"]))
    return js, hand


@pytest.fixture(scope="module")
def reference(cfg):
    """The memory trained from the sample bag as recorded (ordered joints, Point hands)."""
    return train_from_bag(SAMPLE, cfg)


def _write_foreign(path: Path, motion, *, storage: str = "mcap", hand_type: str = "PointStamped",
                   namespace: str = "", seed: int = 0, extra_joints: bool = True,
                   fixed_order: list[int] | None = None) -> Path:
    """A bag written by rosbags' own Writer: every JointState in a random joint order (plus a
    gripper joint the arm does not have), hands as PointStamped or PoseStamped."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = bags.typestore()
    rng = np.random.default_rng(seed)
    js, hand = motion
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9 if storage == "mcap" else 8, storage_plugin=plugin) as w:
        cj = w.add_connection(f"{namespace}/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        ch = w.add_connection(f"{namespace}/hand", f"geometry_msgs/msg/{hand_type}", typestore=store)
        events = []
        for t, q in js:
            names = ARM + (["gripper"] if extra_joints else [])
            pos = list(q) + ([0.02] if extra_joints else [])
            perm = rng.permutation(len(names)) if fixed_order is None else fixed_order
            msg = bags.joint_state([names[k] for k in perm], np.asarray(pos)[perm], stamp_ns=t)
            events.append((t, cj, bags.serialize(msg)))
        for t, (x, y) in hand:
            build = bags.point_stamped if hand_type == "PointStamped" else bags.pose_stamped
            events.append((t, ch, bags.serialize(build(x, y, 0.0, stamp_ns=t, frame_id="world"))))
        for t, c, data in sorted(events, key=lambda e: e[0]):
            w.write(c, t, data)
    return path


@pytest.mark.parametrize("storage,hand_type", [("mcap", "PointStamped"), ("sqlite3", "PoseStamped")])
def test_foreign_bag_with_shuffled_joints_trains_the_same_memory(cfg, motion, reference, tmp_path, storage,
                                                                  hand_type):
    bag = _write_foreign(tmp_path / "foreign", motion, storage=storage, hand_type=hand_type)
    assert bags.bag_info(bag).storage == storage
    res = train_from_bag(bag, cfg, hand_topic="hand")
    assert res.stats.rejected == 0 and res.stats.topics["hand"] == "/hand"
    assert any("gripper" in n for n in res.notes)        # the extra joint is named, and ignored
    assert res.steps_trained == reference.steps_trained > 1000
    np.testing.assert_array_equal(res.planner.ltm.weights, reference.planner.ltm.weights)
    np.testing.assert_array_equal(res.planner.ltm.bitmap, reference.planner.ltm.bitmap)


def test_position_order_would_have_trained_another_memory(cfg, motion, reference, tmp_path):
    """The control for the test above: in a bag whose driver lists the joints as wrist,
    shoulder, elbow, the first message's order (what a reader by position sees) is not the
    arm's; by name it is, and the memory equals the reference."""
    bag = _write_foreign(tmp_path / "fixed_order", motion, extra_joints=False, fixed_order=[2, 0, 1])
    by_position = extract_motion(bag, hand_topic="hand")  # no joint_names: the first message's order
    assert "first message: ['joint_3', 'joint_1', 'joint_2']" in by_position.stats.notes[0]
    by_name = extract_motion(bag, hand_topic="hand", joint_names=ARM)
    assert not np.allclose(by_position[0].theta, by_name[0].theta)
    np.testing.assert_array_equal(by_position[0].theta[:, [1, 2, 0]], by_name[0].theta)
    res = train_from_bag(bag, cfg, hand_topic="hand")      # joint_1 .. joint_3 by default: by name
    np.testing.assert_array_equal(res.planner.ltm.weights, reference.planner.ltm.weights)


def test_joint_name_mismatch_names_missing_and_extra(cfg, motion, tmp_path):
    bag = _write_foreign(tmp_path / "f", motion)
    with pytest.raises(bags.JointMismatchError, match=r"missing \['shoulder', 'wrist'\], extra \[.*'joint_1'"):
        train_from_bag(bag, cfg, hand_topic="hand", joint_names=["shoulder", "joint_2", "wrist"])


def test_two_namespaced_arms(cfg, motion, reference, tmp_path):
    from rosbags.rosbag2 import Writer

    bag = tmp_path / "two"
    _write_foreign(bag, motion, namespace="/arm_left")
    # the same bag with a second arm: merge by writing both into one bag with rosbags
    two = tmp_path / "two_arms"
    store = bags.typestore()
    with Writer(two, version=9, storage_plugin=__import__("rosbags.rosbag2", fromlist=["StoragePlugin"])
                .StoragePlugin.MCAP) as w:
        conns = {}
        for src, ns in ((bag, "/arm_left"), (SAMPLE, None)):
            for m in bags.read_raw(src, ["joint_states", "hand", "hand_position"] if ns else
                                   ["joint_states", "hand_position"]):
                topic = m.topic if ns else "/arm_right" + m.topic
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, m.msgtype, typestore=store)
                w.write(conns[topic], m.timestamp_ns, m.data)
    with pytest.raises(bags.AmbiguousTopicError, match=r"--namespace \(one of \['/arm_left', '/arm_right'\]\)"):
        train_from_bag(two, cfg)
    right = train_from_bag(two, cfg, namespace="/arm_right")
    assert right.stats.topics == {"joint_states": "/arm_right/joint_states", "hand": "/arm_right/hand_position"}
    np.testing.assert_array_equal(right.planner.ltm.weights, reference.planner.ltm.weights)
    left = train_from_bag(two, cfg, namespace="arm_left", hand_topic="hand")
    assert left.stats.topics["joint_states"] == "/arm_left/joint_states"
    np.testing.assert_array_equal(left.planner.ltm.weights, reference.planner.ltm.weights)
    with pytest.raises(bags.NoSuchTopicError, match="arm_middle"):
        train_from_bag(two, cfg, namespace="arm_middle")


def test_idle_time_is_skipped_and_fk_is_announced(cfg, motion, reference, tmp_path):
    """Ten seconds at rest before the motion and a long still stretch in the middle (as a real
    arm's driver publishes while nobody commands it) change nothing that is learned; the stats
    count them. Without hand positions the result says the hand came from forward kinematics."""
    js, hand = motion
    t0, q0 = js[0]
    rate = 10_000_000  # 100 Hz
    rest = [(t0 - rate * k, q0.copy()) for k in range(1000, 0, -1)]
    mid = len(js) // 2
    t_mid, q_mid = js[mid]
    pause = [(t_mid + (k + 1) * 100_000, q_mid.copy()) for k in range(200)]  # 200 still samples, 20 ms
    shift = pause[-1][0] - t_mid
    js2 = rest + js[:mid + 1] + pause + [(t + shift, q) for t, q in js[mid + 1:]]
    hand2 = [(t, hand[0][1]) for t, _ in rest] + [(t, h) for t, h in hand if t <= t_mid]
    hand2 += [(t, dict(hand)[t_mid] if t_mid in dict(hand) else hand[mid][1]) for t, _ in pause]
    hand2 += [(t + shift, h) for t, h in hand if t > t_mid]
    ordered = tmp_path / "idle"
    with bags.BagWriter(ordered, bags.contract_topics(["joint_states", "hand_position"])) as w:
        for t, q in js2:
            w.write_msg("joint_states", t, bags.joint_state(ARM, q))
        for t, h in hand2:
            w.write_msg("hand_position", t, bags.point(*h))
    res = train_from_bag(ordered, cfg, max_gap_s=1.0)
    assert res.stats.idle >= 1000 + 200 - 4
    assert res.steps_trained == reference.steps_trained
    np.testing.assert_array_equal(res.planner.ltm.weights, reference.planner.ltm.weights)

    js_only = tmp_path / "js_only"
    with bags.BagWriter(js_only, bags.contract_topics(["joint_states"])) as w:
        for t, q in js:
            w.write_msg("joint_states", t, bags.joint_state(ARM, q))
    fk = train_from_bag(js_only, cfg)
    assert fk.hand_from_fk and any("forward kinematics" in n for n in fk.notes)
    assert not any("None" in n for n in fk.notes + fk.stats.notes)    # it said "hand left None"
    assert not reference.hand_from_fk and not any("forward kinematics" in n for n in reference.notes)


def test_playback_cli_flags_and_refusal(cfg, motion, tmp_path, capsys):
    from artforms_ros.cli.main import main

    bag = _write_foreign(tmp_path / "ns_bag", motion, namespace="/robot", seed=3)
    out = tmp_path / "m.npz"
    argv = ["playback", str(bag), "--out", str(out), "--namespace", "robot", "--hand-topic", "hand",
            "--joint-names", ",".join(ARM)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "/robot/joint_states" in text and "/robot/hand" in text and "gripper" in text
    assert main(argv) == 2                                         # --out exists: refused
    assert "exists already" in capsys.readouterr().err
    assert main(argv + ["--force"]) == 0
    capsys.readouterr()
    assert main(["playback", str(bag), "--out", str(tmp_path / "x.npz"), "--hand-topic", "",
                 "--joint-states-topic", "/robot/joint_states"]) == 0
    assert "note: the hand positions come from forward kinematics" in capsys.readouterr().out
    assert main(["playback", str(bag), "--out", str(tmp_path / "y.npz"), "--joint-names", "a,b,c"]) == 2
    err = capsys.readouterr().err
    assert "missing ['a', 'b', 'c']" in err and "--joint-names" in err


def test_memory_from_the_shuffled_bag_plans_like_the_recorded_one(cfg, motion, reference, tmp_path):
    """What the joint order means for the planner: the memory trained by name plans exactly as
    the reference (the same runs), the one trained in the first message's order (what playback
    by position did) needs heuristic steps where the reference needs fewer."""
    from artforms_ros.studies.experiment import run_experiment

    bag = _write_foreign(tmp_path / "fixed_order", motion, extra_joints=False, fixed_order=[2, 0, 1])
    by_name = train_from_bag(bag, cfg, hand_topic="hand").planner.ltm
    by_position = train_from_bag(bag, cfg, hand_topic="hand", joint_names=["joint_3", "joint_1", "joint_2"]).planner.ltm

    def heuristic_steps(ltm) -> int:  # on a copy: the run trains the memory it is given
        return sum(r.heuristic_steps for r in run_experiment(cfg, segments=8, ltm=copy.deepcopy(ltm), plots=False,
                                                             progress=False).rows)

    h_ref = heuristic_steps(reference.planner.ltm)
    assert heuristic_steps(by_name) == h_ref
    assert heuristic_steps(by_position) > h_ref


class _OffsetMap:
    """A stand-in for the configuration's joint mapping: planner = offset + direction * robot."""

    def __init__(self, names, direction, offset):
        self.names = tuple(names)
        self.direction, self.offset = np.asarray(direction, float), np.asarray(offset, float)

    def to_planner(self, robot):
        return self.offset + self.direction * np.asarray(robot)


def test_joint_map_hook_converts_the_robot_convention(cfg, motion, reference, tmp_path):
    """A bag in a robot's convention (zero = straight, one joint turning the other way) with its
    own joint names trains the reference memory once the mapping is given."""
    js, hand = motion
    m = _OffsetMap(["shoulder", "elbow", "wrist"], [1, -1, 1], [0.0, np.pi, np.pi])
    robot = tmp_path / "robot"
    with bags.BagWriter(robot, bags.contract_topics(["joint_states", "hand_position"])) as w:
        for t, q in js:
            w.write_msg("joint_states", t, bags.joint_state(m.names, m.direction * (q - m.offset)))
        for t, h in hand:
            w.write_msg("hand_position", t, bags.point(*h))
    res = train_from_bag(robot, cfg, joint_map=m)
    assert res.steps_trained == reference.steps_trained
    np.testing.assert_allclose(res.planner.ltm.weights, reference.planner.ltm.weights, atol=1e-9)
    with pytest.raises(bags.JointMismatchError):       # without it the names alone do not fit
        train_from_bag(robot, cfg)


def test_bag_in_the_robots_joint_convention_trains_through_the_configured_mapping(cfg, motion, reference, tmp_path):
    """A robot whose zero is the straight arm (URDF habit) and whose joints turn the other way:
    its bag, played with the configuration's joint_directions / joint_offsets_deg, trains the
    memory the planner-convention bag trains; without the mapping the memory differs."""
    from artforms_ros.core.config import make_config
    from artforms_ros.core.joint_map import joint_map_from_config

    mapped_cfg = make_config({**dict(cfg), "joint_directions": [1.0, -1.0, -1.0], "joint_offsets_deg": [0.0, 180.0, 180.0]})
    jm = joint_map_from_config(mapped_cfg, ARM)
    js, hand = motion
    robot = ([(t, jm.to_robot(q)) for t, q in js], hand)
    bag = _write_foreign(tmp_path / "urdf", robot, extra_joints=False)
    res = train_from_bag(bag, mapped_cfg, hand_topic="hand")
    assert res.steps_trained == reference.steps_trained
    assert np.allclose(res.planner.ltm.weights, reference.planner.ltm.weights, atol=1e-9)
    raw = train_from_bag(bag, cfg, hand_topic="hand")       # the same bag read as if in the planner's convention
    assert not np.allclose(raw.planner.ltm.weights, reference.planner.ltm.weights, atol=1e-6)


def test_a_bag_without_the_joint_states_topic_says_what_it_has(cfg, motion, tmp_path):
    """A bag whose JointState topic has another name is told to name it (and which it is); a bag
    with no JointState topic at all is told so, not to name a topic it does not have."""
    js, hand = motion
    other = tmp_path / "other"
    with bags.BagWriter(other, {"/robot/positions": ("sensor_msgs/msg/JointState", "reliable"),
                                "hand_position": bags.contract_topics(["hand_position"])["hand_position"]}) as w:
        for t, q in js[:5]:
            w.write_msg("/robot/positions", t, bags.joint_state(ARM, q))
    with pytest.raises(bags.NoSuchTopicError, match=r"JointState topics are \['/robot/positions'\]: name one"):
        train_from_bag(other, cfg)
    none = tmp_path / "none"
    with bags.BagWriter(none, bags.contract_topics(["hand_position"])) as w:
        for t, h in hand[:5]:
            w.write_msg("hand_position", t, bags.point(*h))
    with pytest.raises(bags.NoSuchTopicError, match="holds no sensor_msgs/msg/JointState topic at all") as e:
        train_from_bag(none, cfg)
    assert "--joint-states-topic" not in str(e.value)
