"""rosbag2/MCAP recording and reading without a ROS installation.

* :mod:`.writer` -- :class:`BagWriter`: a rosbag2 directory with one CRC-protected MCAP file,
  readable by rosbags and mcap at every checkpoint (also after a SIGKILL of the writer).
* :mod:`.reader` -- :func:`read_messages`, :func:`read_raw`, :func:`bag_info`: the own linear
  MCAP reader (every CRC checked; files cut short or with a garbage tail salvaged with a
  warning), and rosbags for sqlite3 bags; typed records in :mod:`.records`.
* :mod:`.recover` -- :func:`recover_bag`, :func:`check_bag`: rewrite what is intact into a
  valid bag; the ``artforms bag info|check|recover`` commands (:mod:`.cli`).
* :mod:`.messages` -- the rosbags typestore, CDR, message builders.
* :mod:`.errors` -- one exception type per failure, all deriving from BagError.

The topic contract (names, types, QoS) comes from :mod:`artforms_ros.core.contract` only. This
package never imports rclpy.
"""

from __future__ import annotations

from artforms_ros.core.contract import contract_topics
from artforms_ros.bags.errors import *  # noqa: F401,F403
from artforms_ros.bags.errors import __all__ as _errors_all
from artforms_ros.bags.messages import (clock, deserialize, header, joint_state, msg_class, normalize_msgtype, point, point_stamped,
                       pose_stamped, serialize, time_msg, typestore)
from artforms_ros.bags.reader import BagSource, McapScanner, bag_info, find_topic, open_bag, read_messages, read_raw, topic_candidates
from artforms_ros.bags.records import BagInfo, BagMessage, ChannelRecord, Damage, RawMessage, SchemaRecord, TopicInfo
from artforms_ros.bags.recover import CheckReport, check_bag, recover_bag
from artforms_ros.bags.writer import BagWriter

__all__ = [
    *_errors_all, "BagWriter", "BagMessage", "RawMessage", "TopicInfo", "BagInfo", "Damage", "SchemaRecord",
    "ChannelRecord", "BagSource", "McapScanner", "open_bag", "typestore", "normalize_msgtype", "serialize",
    "deserialize", "msg_class", "time_msg", "header", "point", "point_stamped", "pose_stamped", "joint_state", "clock",
    "read_messages", "read_raw", "bag_info", "find_topic", "topic_candidates", "recover_bag", "check_bag",
    "CheckReport",
    "contract_topics",  # from artforms_ros.core.contract, for callers of the former bags module
]
