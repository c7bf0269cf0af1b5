"""``artforms run`` and ``artforms playback`` (registered into the ``artforms`` command by cli.py).

    artforms run [--config FILE] [--segments N] [--record DIR | --no-record] [--domain-id D]
                 [--out DIR [--resume | --force]] [--autosave-period S] [--timeout S] [--json]
                 [--namespace NS] [--joint-names a,b,c] [--driver sim|external [--bridge] [--hand-fk]
                 [--joint-states-topic T] [--hand-type K]] [--params-file FILE] [--foxglove [PORT]]
        The three nodes as separate processes over DDS on this machine (launcher.run_hierarchy),
        plus a recorder; a progress bar with ETA on a terminal; prints the learning summary (a
        short table; the keys of summary.json with --json) and where the bag and memory went. An
        --out that holds a run is continued with --resume, replaced with --force, otherwise refused. Exit 0 on success,
        non-zero with a one-line message if a node failed or the run cannot start.

    artforms check-driver [--namespace NS] [--config FILE] [--joint-names a,b,c] [--timeout S]
                          [--tolerance-deg D] [--hand-tolerance L] [--stale S] [--domain-id D] [--json]
                          [--joint-states-topic T] [--command-topic T] [--hand-topic T] [--hand-type K]
        Drive whatever node answers in NS in place of servo_sim through a short scripted sequence
        and report PASS/FAIL per rule (check_driver.py). Exit 0 if every rule passes, else 1.

    artforms playback BAG --out OUT.npz [--force] [--memory IN.npz] [--config FILE]
                      [--joint-states-topic T] [--hand-topic T] [--namespace NS] [--joint-names a,b,c]
        Train a memory from the joint_states (+ hand positions) recorded in BAG
        (playback.train_from_bag); prints the topics used, memory vectors before and after, the
        unit steps used, the messages rejected and notes (hand from forward kinematics, extra
        joints). Works on a bag holding only a JointState topic, from any writer.
"""

from __future__ import annotations

import argparse
import json
import sys

from artforms_ros.core.paths import DEFAULT_CONFIG
from artforms_ros.ros.foxglove_params import DEFAULT_PORT as FOXGLOVE_PORT


def _cmd_run(a: argparse.Namespace) -> int:
    from artforms_ros.cli.main import names_list
    from artforms_ros.core.metrics import summary_lines
    from artforms_ros.run.launcher import run_hierarchy

    record = False if a.no_record else (a.record or None)
    try:
        names = names_list(a.joint_names)
        res = run_hierarchy(a.config, segments=a.segments, record=record, out_dir=a.out, domain_id=a.domain_id,
                            timeout_s=a.timeout, resume=a.resume, force=a.force, autosave_period=a.autosave_period,
                            namespace=a.namespace, joint_names=names, driver=a.driver, params_file=a.params_file,
                            hand_fk=a.hand_fk, bridge=a.bridge, joint_states_topic=a.joint_states_topic,
                            hand_type=a.hand_type, foxglove=a.foxglove)
    except KeyboardInterrupt:
        print("artforms run: interrupted; every node was stopped", file=sys.stderr)
        return 130
    if a.json:
        print(json.dumps(res.summary, indent=2, sort_keys=True))
    else:
        print("\n".join(summary_lines(res.summary)))
    if res.resumed:
        print(f"resumed: {res.resumed}")
    t = res.task
    print(f"TASK: {t.get('reached', '?')}/{t.get('segments', '?')} segments reached, {t.get('failed', '?')} failed, "
          f"{t.get('skipped_targets', 0)} targets skipped (unreachable)")
    print(f"memory: {res.memory_file}")
    print(f"metrics: {res.out_dir / 'metrics.csv'}, summary: {res.out_dir / 'summary.json'}, logs: "
          f"{res.out_dir / 'logs'}")
    print(f"bag: {res.bag}" if res.bag else "bag: not recorded (--no-record)")
    return 0


def _cmd_playback(a: argparse.Namespace) -> int:
    from artforms_ros.core.config import load_config
    from artforms_ros.core.paths import config_file
    from artforms_ros.cli.main import names_list
    from artforms_ros.studies.playback import train_from_bag

    cfg = load_config(config_file(a.config))
    names = names_list(a.joint_names)
    res = train_from_bag(a.bag, cfg, memory=a.memory, out=a.out, joint_names=names,
                         joint_states_topic=a.joint_states_topic, hand_topic=a.hand_topic or None,
                         namespace=a.namespace, overwrite=a.force)
    st = res.stats
    print(f"bag {a.bag}: topics {st.topics}")
    print(f"{st.joint_states} joint_states, {st.hand_positions} hand messages; "
          f"{res.stretches} stretches of motion, {st.accepted} samples used, {st.idle + st.before_command} idle "
          f"samples skipped, {st.rejected} messages rejected (wrong length {st.wrong_length}, missing joints "
          f"{st.unknown_names}, unnamed {st.unnamed}, non-finite {st.non_finite}), {st.unmatched} without a hand "
          "position")
    for w in res.warnings:
        print(f"warning: {w}")
    for n in res.notes:
        print(f"note: {n}")
    print(f"unit hand steps: {res.steps_cut} cut, {res.steps_trained} trained "
          f"(codes {dict(sorted(res.codes.items()))})")
    print(f"memory vectors: {res.memory_vectors_before} before, {res.memory_vectors_after} after")
    print(f"wrote {a.out}")
    return 0


def _cmd_check_driver(a: argparse.Namespace) -> int:
    from artforms_ros.ros.check_driver import cli

    return cli(a)


def register(sub) -> None:
    r = sub.add_parser("run", help="the TASK/PRIM/SERVO hierarchy as ROS 2 processes over DDS, recorded to MCAP")
    r.add_argument("--config", default=DEFAULT_CONFIG, help="YAML file or shipped config name")
    r.add_argument("--segments", type=int, default=None, help="path segments (default: max_passes)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--record", metavar="DIR", default=None, help="bag directory (default bags/run_<timestamp>)")
    g.add_argument("--no-record", action="store_true", help="do not record a bag")
    r.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: a free one of its own in 110-232, with no nodes on it)")
    r.add_argument("--out", default=None, help="output directory (default runs/run_<timestamp>)")
    ow = r.add_mutually_exclusive_group()
    ow.add_argument("--resume", action="store_true", help="continue the run in --out (memory, metrics, task.json)")
    ow.add_argument("--force", action="store_true", help="replace the run in --out")
    r.add_argument("--autosave-period", type=float, default=None,
                   help="PRIM saves its memory this often while it learns, s (default 2; it also saves every "
                        "few segments)")
    r.add_argument("--timeout", type=float, default=None, help="give up after this many seconds")
    r.add_argument("--namespace", default=None, help="run every node in this namespace (/arm: the arm's topics "
                   "are /arm/joint_states, ...; /diagnostics stays global)")
    r.add_argument("--joint-names", default=None, metavar="a,b,c", help="the arm's joint names, base to hand "
                   "(SERVO publishes them, PRIM expects them; default joint_1..joint_n)")
    r.add_argument("--driver", choices=("sim", "external"), default="sim", help="sim: servo_sim is the arm; "
                   "external: a driver already running in --namespace is (a real arm): check-driver runs first and "
                   "the run stops with its report unless every rule passes")
    r.add_argument("--params-file", default=None, help="a ROS parameter file given to every node the run starts "
                   "(e.g. the bridge's controller_joints and output)")
    r.add_argument("--bridge", action="store_true", help="with --driver external: start the joint_command bridge "
                   "(a ros2_control robot: JointTrajectory or Float64MultiArray, set in --params-file)")
    r.add_argument("--hand-fk", action="store_true", help="with --driver external: start hand_fk (the hand from "
                   "the joint states, for a robot without a hand sensor)")
    r.add_argument("--joint-states-topic", default=None, help="where the driver publishes its joint states "
                   "(/joint_states for a ros2_control joint_state_broadcaster)")
    r.add_argument("--hand-type", default=None, choices=("point", "point_stamped", "pose_stamped"),
                   help="the hand's message type (default: the nodes' own default, point)")
    r.add_argument("--foxglove", type=int, nargs="?", const=FOXGLOVE_PORT, default=None, metavar="PORT",
                   help=f"relay the run's topics live to a Foxglove WebSocket server on PORT (default {FOXGLOVE_PORT}): "
                        "in Foxglove, Open connection -> Foxglove WebSocket -> ws://localhost:PORT")
    r.add_argument("--json", action="store_true", help="print the whole summary (summary.json) instead of the "
                   "short table")
    r.set_defaults(fn=_cmd_run)

    p = sub.add_parser("playback", help="train a memory from a bag's joint_states + hand_position")
    p.add_argument("bag", help="rosbag2 directory (MCAP or sqlite3) or .mcap file")
    p.add_argument("--out", required=True, help="trained memory (.npz), written atomically")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.add_argument("--memory", default=None, help="start from this memory (must match the configuration)")
    p.add_argument("--config", default=DEFAULT_CONFIG, help="configuration of the arm and CMAC")
    p.add_argument("--joint-states-topic", default="joint_states", help="sensor_msgs/JointState topic")
    p.add_argument("--hand-topic", default="hand_position",
                   help="hand topic (Point, PointStamped or PoseStamped); '' = forward kinematics")
    p.add_argument("--namespace", default=None, help="the arm's namespace in a bag holding several")
    p.add_argument("--joint-names", default=None,
                   help="comma-separated joint names in the bag, base to hand (default joint_1 .. joint_n)")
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
