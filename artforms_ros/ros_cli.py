"""``artforms run`` and ``artforms playback`` (registered into the ``artforms`` command by cli.py).

    artforms run [--config FILE] [--segments N] [--record DIR | --no-record] [--domain-id D]
                 [--out DIR] [--timeout S]
        The three nodes as separate processes over DDS on this machine (launcher.run_hierarchy),
        plus a recorder; prints the learning summary (the keys of summary.json) and where the
        bag and memory went. Exit 0 on success, non-zero with a message if a node failed.

    artforms check-driver [--namespace NS] [--config FILE] [--joint-names a,b,c] [--timeout S]
                          [--tolerance-deg D] [--hand-tolerance L] [--stale S] [--domain-id D] [--json]
                          [--joint-states-topic T] [--command-topic T] [--hand-topic T] [--hand-type K]
        Drive whatever node answers in NS in place of servo_sim through a short scripted sequence
        and report PASS/FAIL per rule (check_driver.py). Exit 0 if every rule passes, else 1.

    artforms playback BAG --out OUT.npz [--memory IN.npz] [--config FILE]
        Train a memory from the joint_states (+ hand_position) recorded in BAG
        (playback.train_from_bag); prints memory vectors before and after, the unit steps used
        and the messages rejected. Works on a bag holding only those two topics.
"""

from __future__ import annotations

import argparse
import json
import sys

from .paths import DEFAULT_CONFIG


def _cmd_run(a: argparse.Namespace) -> int:
    from .launcher import run_hierarchy

    record = False if a.no_record else (a.record or None)
    try:
        res = run_hierarchy(a.config, segments=a.segments, record=record, out_dir=a.out, domain_id=a.domain_id,
                            timeout_s=a.timeout)
    except KeyboardInterrupt:
        print("artforms run: interrupted; every node was stopped", file=sys.stderr)
        return 130
    print(json.dumps(res.summary, indent=2, sort_keys=True))
    t = res.task
    print(f"TASK: {t.get('reached', '?')}/{t.get('segments', '?')} segments reached, {t.get('failed', '?')} failed, "
          f"{t.get('skipped_targets', 0)} targets skipped (unreachable)")
    print(f"planning steps over DDS: {res.summary['total_steps']} at {res.summary['steps_per_second']:.0f} steps/s")
    print(f"memory: {res.memory_file}")
    print(f"metrics: {res.out_dir / 'metrics.csv'}, summary: {res.out_dir / 'summary.json'}, logs: "
          f"{res.out_dir / 'logs'}")
    print(f"bag: {res.bag}" if res.bag else "bag: not recorded (--no-record)")
    return 0


def _cmd_playback(a: argparse.Namespace) -> int:
    from .config import load_config
    from .paths import config_file
    from .playback import train_from_bag

    cfg = load_config(config_file(a.config))
    res = train_from_bag(a.bag, cfg, memory=a.memory, out=a.out)
    st = res.stats
    print(f"bag {a.bag}: {st.joint_states} joint_states, {st.hand_positions} hand_position messages; "
          f"{res.stretches} stretches of motion, {st.accepted} samples used, {st.rejected} messages rejected "
          f"(wrong length {st.wrong_length}, unknown names {st.unknown_names}, non-finite {st.non_finite}), "
          f"{st.unmatched} without a hand position")
    for w in res.warnings:
        print(f"warning: {w}")
    print(f"unit hand steps: {res.steps_cut} cut, {res.steps_trained} trained "
          f"(codes {dict(sorted(res.codes.items()))})")
    print(f"memory vectors: {res.memory_vectors_before} before, {res.memory_vectors_after} after")
    print(f"wrote {a.out}")
    return 0


def _cmd_check_driver(a: argparse.Namespace) -> int:
    from .check_driver import cli

    return cli(a)


def register(sub) -> None:
    r = sub.add_parser("run", help="the TASK/PRIM/SERVO hierarchy as ROS 2 processes over DDS, recorded to MCAP")
    r.add_argument("--config", default=DEFAULT_CONFIG, help="YAML file or shipped config name")
    r.add_argument("--segments", type=int, default=None, help="path segments (default: max_passes)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--record", metavar="DIR", default=None, help="bag directory (default bags/run_<timestamp>)")
    g.add_argument("--no-record", action="store_true", help="do not record a bag")
    r.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: one of its own, 110-209)")
    r.add_argument("--out", default=None, help="output directory (default runs/run_<timestamp>)")
    r.add_argument("--timeout", type=float, default=None, help="give up after this many seconds")
    r.set_defaults(fn=_cmd_run)

    p = sub.add_parser("playback", help="train a memory from a bag's joint_states + hand_position")
    p.add_argument("bag", help="rosbag2 directory or .mcap file")
    p.add_argument("--out", required=True, help="trained memory (.npz), written atomically")
    p.add_argument("--memory", default=None, help="start from this memory (must match the configuration)")
    p.add_argument("--config", default=DEFAULT_CONFIG, help="configuration of the arm and CMAC")
    p.set_defaults(fn=_cmd_playback)

    c = sub.add_parser("check-driver", help="check that the node in place of servo_sim honours the topic contract")
    c.add_argument("--namespace", default="", help="namespace of the arm's topics (default: none)")
    c.add_argument("--config", default=DEFAULT_CONFIG, help="configuration of the arm (links, joint stops)")
    c.add_argument("--joint-names", default=None, help="comma-separated joint names (default joint_1 .. joint_n)")
    c.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for each response")
    c.add_argument("--tolerance-deg", type=float, default=0.05, help="reached / drift / limit tolerance (deg)")
    c.add_argument("--hand-tolerance", type=float, default=None,
                   help="hand_position vs forward kinematics (lu; default 1%% of the reach)")
    c.add_argument("--stale", type=float, default=1.5, help="seconds without commands in the stale-command rule")
    c.add_argument("--joint-states-topic", default="joint_states",
                   help="the driver's joint states, e.g. /joint_states (robot convention; default: in the namespace)")
    c.add_argument("--command-topic", default="joint_command", help="where JointState commands go")
    c.add_argument("--hand-topic", default="hand_position", help="the hand (e.g. from hand_fk or a tracker)")
    c.add_argument("--hand-type", default="point", choices=("point", "point_stamped", "pose_stamped"),
                   help="message type of the hand")
    c.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.set_defaults(fn=_cmd_check_driver)
