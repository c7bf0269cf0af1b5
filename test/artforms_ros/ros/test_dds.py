"""The shipped Fast DDS profile keeps a node's sockets on loopback (and the discovery multicast
group), and nodes using it still talk to a plain LOCALHOST participant. Domain 80..84."""

from __future__ import annotations

import ipaddress
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from artforms_ros.ros.dds import describe_discovery, fastdds_env, fastdds_profile
from ros_testing import stop_process


def test_fastdds_env_only_for_one_machine_and_never_over_the_users_choice():
    add = fastdds_env({})
    assert add["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert add["FASTDDS_DEFAULT_PROFILES_FILE"] == str(fastdds_profile()) and len(add) == 2
    assert fastdds_env({"ROS_DISTRO": "jazzy"})["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(fastdds_profile())
    assert fastdds_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) == add
    for user in ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, {"ROS_STATIC_PEERS": "10.0.0.2"},
                 {"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}, {"FASTRTPS_DEFAULT_PROFILES_FILE": "/x.xml"},
                 {"ARTFORMS_FASTDDS_PROFILE": "off"}, {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}):
        assert fastdds_env(user) == {}, user
    assert fastdds_env({**add}) == {}     # idempotent: a child of a configured process keeps it


def test_the_discovery_is_described_as_what_it_means():
    """check-driver printed 'discovery SYSTEM_DEFAULT' under an exported LOCALHOST: the range the
    loopback profile needs, which reads like the opposite of what it does."""
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env.update(fastdds_env(env))
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    text = describe_discovery(env)
    assert text.startswith("this machine only") and "SYSTEM_DEFAULT" not in text
    assert describe_discovery({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) == "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET"
    assert "profile /x.xml" in describe_discovery({"FASTDDS_DEFAULT_PROFILES_FILE": "/x.xml"})


def test_profile_allows_only_loopback_and_shared_memory():
    ns = {"d": "http://www.eprosima.com"}
    root = ET.parse(fastdds_profile()).getroot()
    kinds = [t.findtext("d:type", namespaces=ns) for t in root.iter("{http://www.eprosima.com}transport_descriptor")]
    assert sorted(kinds) == ["SHM", "UDPv4"]
    allowed = [i.get("name") for i in root.iter("{http://www.eprosima.com}interface")]
    assert allowed == ["127.0.0.1"]
    assert root.find(".//d:useBuiltinTransports", ns).text == "false"


def _udp_sockets(pid: int) -> list[str]:
    """Local addresses of the UDP sockets of a process (from /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        f = line.split()
        if f[9] in inodes:
            hexip = f[1].split(":")[0]
            out.append(str(ipaddress.IPv4Address(bytes(reversed(bytes.fromhex(hexip))))))
    return out


@pytest.mark.skipif(not Path("/proc/net/udp").is_file(), reason="needs Linux /proc")
def test_a_node_started_like_artforms_run_binds_only_loopback(monkeypatch, tmp_path, ros_domain):
    from artforms_ros.run.processes import node_env

    env = node_env(ros_domain)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    log = open(tmp_path / "servo.log", "wb")
    p = subprocess.Popen([sys.executable, "-m", "servo_sim.servo_node", "--ros-args", "-p", "plant:=kinematic"],
                         env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        # a plain LOCALHOST participant without the profile (as a user's tool) still hears it
        from artforms_ros.ros.check_driver import CheckOptions, check_driver

        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        for k in ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE"):
            monkeypatch.delenv(k, raising=False)
        rep = check_driver("", options=CheckOptions(timeout=15.0, stale_s=0.3), domain_id=ros_domain)
        assert rep.passed, rep.text()
        addrs = _udp_sockets(p.pid)
        assert addrs, "no UDP sockets found"
        bad = [a for a in addrs if not (ipaddress.IPv4Address(a).is_loopback or ipaddress.IPv4Address(a).is_multicast)]
        assert not bad, f"sockets bound to {bad} (all: {addrs})"
    finally:
        stop_process(p)
        log.close()
    assert p.returncode == 0, (tmp_path / "servo.log").read_text()
