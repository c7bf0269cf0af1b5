"""contract: the topic contract as data (names, types, QoS), status names."""

import pytest

from artforms_ros.core.contract import (CONTRACT_TOPICS, QOS_PROFILES, TOPICS, ContractError, SegmentState, StatusKind,
                                        contract_topics, qos_spec, recorded_topics, split_status_name, status_name,
                                        topic)


def test_every_topic_has_a_known_type_and_profiles():
    for key, t in TOPICS.items():
        assert t.name.lstrip("/") == key
        assert t.msgtype.count("/") == 2 and "/msg/" in t.msgtype
        assert t.publisher_qos in QOS_PROFILES and t.subscriber_qos in QOS_PROFILES
    assert CONTRACT_TOPICS["joint_states"] == ("sensor_msgs/msg/JointState", "reliable")


def test_a_best_effort_subscription_matches_a_reliable_publisher_but_not_the_other_way():
    # DDS matching: a subscriber may ask for less than the publisher offers
    for t in TOPICS.values():
        assert t.offered.reliable or not t.requested.reliable, t.name
        assert t.offered.transient_local or not t.requested.transient_local, t.name


def test_lookups_name_the_known_entries_when_they_fail():
    assert topic("/target") is topic("target")
    with pytest.raises(ContractError, match="joint_states"):
        topic("joint_state")
    with pytest.raises(ContractError):
        qos_spec("fast")
    assert qos_spec("latched").transient_local


def test_default_recording_leaves_optional_topics_to_appear():
    rec = contract_topics()
    assert "/clock" not in rec and "joint_states" in rec
    assert "/clock" in recorded_topics()
    assert contract_topics(["target"]) == {"target": CONTRACT_TOPICS["target"]}
    assert QOS_PROFILES["reliable"].rosbag2(depth=3)["depth"] == 3


def test_status_names_round_trip():
    n = status_name("artforms_prim", StatusKind.SEGMENT)
    assert n == "artforms_prim: segment" and split_status_name(n) == ("artforms_prim", "segment")
    assert split_status_name("plain") == ("", "plain")
    with pytest.raises(ValueError):
        status_name("x", "nonsense")
    assert SegmentState("completed") is SegmentState.COMPLETED
