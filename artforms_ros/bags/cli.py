"""``artforms bag info|check|recover`` (registered into the ``artforms`` command by cli.py).

    artforms bag info BAG        topics, types, counts, time range, state of the files
    artforms bag check BAG       does every reader (own, rosbags, mcap) open it fully? exit 1 if not
    artforms bag recover BAG [--out DIR]
                                 rewrite what is intact (a bag cut short by a kill, a garbage tail,
                                 no metadata.yaml) into a valid bag (default DIR: BAG_recovered)
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _print_info(info, label: str = "") -> None:
    span = (info.end_ns - info.start_ns) * 1e-9 if info.start_ns is not None else 0.0
    print(f"{label}storage {info.storage}, {len(info.files)} file(s), {info.message_count} messages over {span:.3f} s"
          + ("" if info.healthy else " (NOT CLEAN: see below)"))
    width = max((len(t) for t in info.topics), default=5)
    for name, t in sorted(info.topics.items()):
        print(f"  {name:<{width}}  {t.count:>8}  {t.msgtype}")
    for d in info.damage:
        print(f"  {d.file.name}: reading stopped at byte {d.offset} of {d.size} ({d.reason}); "
              f"{d.dropped_bytes} bytes unused")
    if info.salvaged_unverified:
        print(f"  {info.salvaged_unverified} messages from a cut-off chunk (no CRC)")


def _cmd_info(a: argparse.Namespace) -> int:
    from artforms_ros.bags.reader import bag_info

    _print_info(bag_info(a.bag), f"{a.bag}: ")
    return 0


def _cmd_check(a: argparse.Namespace) -> int:
    from artforms_ros.bags.recover import check_bag

    rep = check_bag(a.bag)
    for name, state in rep.readers.items():
        print(f"{name:>9}: {state}")
    for p in rep.problems:
        print(f"problem: {p}")
    print(f"{a.bag}: {'OK' if rep.ok else 'NOT OK (artforms bag recover writes a clean copy)'}")
    return 0 if rep.ok else 1


def _cmd_recover(a: argparse.Namespace) -> int:
    from artforms_ros.bags.recover import check_bag, recover_bag

    out = Path(a.out) if a.out else Path(str(Path(a.bag)).rstrip("/") + "_recovered")
    info = recover_bag(a.bag, out)
    _print_info(info, f"wrote {out}: ")
    rep = check_bag(out)
    print("readers: " + ", ".join(f"{k} {v}" for k, v in rep.readers.items()))
    return 0 if rep.ok else 1


def register(sub) -> None:
    b = sub.add_parser("bag", help="inspect, check and repair rosbag2/MCAP bags")
    bs = b.add_subparsers(dest="bag_cmd", required=True)
    i = bs.add_parser("info", help="topics, types, counts, time range, state of the files")
    i.add_argument("bag", help="rosbag2 directory or .mcap file")
    i.set_defaults(fn=_cmd_info)
    c = bs.add_parser("check", help="do the own reader, rosbags and mcap all read every message? (exit 1 if not)")
    c.add_argument("bag")
    c.set_defaults(fn=_cmd_check)
    r = bs.add_parser("recover", help="rewrite the intact messages of a damaged bag into a valid one")
    r.add_argument("bag")
    r.add_argument("--out", default=None, help="output bag directory (default: BAG_recovered)")
    r.set_defaults(fn=_cmd_recover)
