"""DDS transport settings for one machine: the shipped Fast DDS profile (ROS-free).

With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone, Fast DDS still binds UDP sockets on
0.0.0.0 and on the host's external address (discovery is limited, the sockets are not). The
profile ``config/fastdds_localhost.xml`` replaces the built-in transports by shared memory and
UDP on 127.0.0.1 only. rmw_fastrtps adds transports of its own for ``LOCALHOST`` (measured with
``ss -uanp``: a socket on 0.0.0.0 and one on the external address remain), so the profile is
used with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, which leaves discovery to Fast DDS
and thus to the profile: every socket is then on 127.0.0.1 (and the discovery multicast group,
joined on the loopback interface only). Nodes that use it still discover nodes on the same
machine that do not (e.g. a ``ros2`` CLI with the default settings).

:func:`fastdds_env` is the one decision, used by ``artforms run``, the launch file and every
node's ``main()``:

* the user chose a Fast DDS profile (``FASTDDS_DEFAULT_PROFILES_FILE`` or the Fast DDS 2.x
  ``FASTRTPS_DEFAULT_PROFILES_FILE``) -> nothing changes;
* the user chose a discovery range other than LOCALHOST (``SUBNET``, ``OFF``, ...) or static
  peers (``ROS_STATIC_PEERS``), i.e. several machines -> nothing changes;
* ``ARTFORMS_FASTDDS_PROFILE=off`` -> nothing changes;
* otherwise (unset, or LOCALHOST: one machine) -> the profile and ``SYSTEM_DEFAULT``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

__all__ = ["LOCALHOST_PROFILE", "fastdds_profile", "fastdds_env", "apply_fastdds_env", "profile_variable",
           "describe_discovery"]

LOCALHOST_PROFILE = "fastdds_localhost.xml"
PROFILE_VARS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")


def fastdds_profile(name: str = LOCALHOST_PROFILE) -> Path:
    """The shipped profile's path (share directory or source checkout)."""
    from artforms_ros.core.paths import config_file

    return config_file(name).resolve()


def fastdds_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment variables to ADD to ``base`` (default ``os.environ``) so that Fast DDS
    stays on loopback and shared memory on one machine; ``{}`` when the user chose otherwise
    (see the module docstring)."""
    env = os.environ if base is None else base
    if any(env.get(k) for k in PROFILE_VARS):
        # already ours (this process put it in place for its own participants): the same range
        ours = str(fastdds_profile())
        if any(env.get(k) == ours for k in PROFILE_VARS) and \
                env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() in ("", "LOCALHOST"):
            return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}
        return {}
    if env.get("ARTFORMS_FASTDDS_PROFILE", "").strip().lower() in ("0", "off", "false", "no"):
        return {}
    rng = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper()
    if rng not in ("", "LOCALHOST") or env.get("ROS_STATIC_PEERS"):
        return {}
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp"):
        return {}
    return {profile_variable(env): str(fastdds_profile()), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


def profile_variable(env: Mapping[str, str]) -> str:
    """Fast DDS 3 (Kilted and newer, the PyPI wheels) reads FASTDDS_DEFAULT_PROFILES_FILE and warns
    about the old name; Fast DDS 2 (Jazzy: 2.14, which has the ``interfaces`` allow-list the
    profile uses) reads only FASTRTPS_DEFAULT_PROFILES_FILE."""
    return ("FASTRTPS_DEFAULT_PROFILES_FILE" if env.get("ROS_DISTRO", "").lower() in ("humble", "iron", "jazzy")
            else "FASTDDS_DEFAULT_PROFILES_FILE")


def apply_fastdds_env() -> dict[str, str]:
    """Put :func:`fastdds_env` into this process's environment (before ``rclpy.init``: Fast DDS
    reads it when the first participant is created); returns what was set."""
    add = fastdds_env()
    os.environ.update(add)
    return add


def describe_discovery(base: Mapping[str, str] | None = None) -> str:
    """What the DDS settings of ``base`` (default ``os.environ``) mean, for a user: "this machine
    only" when the shipped profile is in place (its ``SYSTEM_DEFAULT`` range is how the profile
    keeps every socket on loopback, not a wider discovery), else the range and any profile."""
    env = os.environ if base is None else base
    profile = next((env[k] for k in PROFILE_VARS if env.get(k)), "")
    rng = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip() or "unset (SUBNET)"
    if profile and profile == str(fastdds_profile()):
        return f"this machine only (Fast DDS on loopback and shared memory: {LOCALHOST_PROFILE})"
    return f"ROS_AUTOMATIC_DISCOVERY_RANGE={rng}" + (f", Fast DDS profile {profile}" if profile else "") + \
        (f", ROS_STATIC_PEERS={env['ROS_STATIC_PEERS']}" if env.get("ROS_STATIC_PEERS") else "")
