"""Fault campaigns against a running `artforms run` (localhost, a leased domain of its own).

    .venv/bin/python scripts/fault_campaign.py [--segments 200] [--command-sources NODE,...] [KIND ...]

KIND: clean | forged_cmd | forged_state | target_flood | obstacle_flood | foreign_control (default:
all). For each,
a run of the default 3-joint configuration with an independent rclpy process (the "forger")
publishing on the run's domain from 3 s in:

* forged_cmd: 20 joint_commands, one a second, 5 of them 1e308, the others random postures;
* forged_state: 40 finite joint_states, two a second, some 1e308 rad;
* target_flood: 8000 invalid targets (NaN or 1e9 lu away) at ~660/s;
* obstacle_flood: one obstacle of radius 1e308, then 3000 obstacles 1000 lu away;
* foreign_control: a node that is not a control source, every second for 10 s: one reachable
  target, one obstacle on the arm's workspace, a call of PRIM's clear_memory and a set of PRIM's
  step_timeout (its replies are counted: "foreign_accepted" must stay 0).

Prints one JSON line per run: segments, PRIM's completed count, TASK's reached count and its
results, metrics.csv rows, postural error over the last 100 segments, and the counters of the
defences (untrained moves, rejected targets / obstacles / joint states, extra publishers,
re-issued targets; servo_sim's refused_source / refused_out_of_range as the forger last heard them
on /diagnostics). Output directories go to a temporary directory, removed afterwards.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

KINDS = ("clean", "forged_cmd", "forged_state", "target_flood", "obstacle_flood", "foreign_control")


def forger(kind: str) -> None:
    """The forging process (ROS_DOMAIN_ID from the environment). It listens to /diagnostics and
    prints, as one JSON line at the end, the last counters of servo_sim's health status it saw."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Point
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
    from artforms_ros.ros.ros_contract import qos, qos_profile

    rclpy.init()
    node = Node("forger")
    servo: dict[str, str] = {}

    def on_diag(msg) -> None:
        for st in msg.status:
            if st.name == "servo_sim: health":
                servo.update({kv.key: kv.value for kv in st.values})

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, qos("diagnostics", 100))

    def pause(seconds: float) -> None:   # sleep while hearing /diagnostics
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    rng = random.Random(1)
    names = ["joint_1", "joint_2", "joint_3"]
    replies: dict[str, int] = {}
    pause(3.0)
    if kind in ("forged_cmd", "forged_state"):
        topic, count, period, every = (("joint_command", 20, 1.0, 4) if kind == "forged_cmd"
                                       else ("joint_states", 40, 0.5, 5))
        pub = node.create_publisher(JointState, topic, qos_profile("reliable"))
        end = time.monotonic() + 10.0   # matched first: a sample published before that is dropped by DDS
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            pause(0.05)
        for k in range(count):
            first = 1e308 if k % every == 0 else rng.uniform(0.3, 3.5)
            pub.publish(JointState(name=names, position=[first, rng.uniform(0.3, 3.5), rng.uniform(0.3, 3.5)]))
            pause(period)
    elif kind == "target_flood":
        pub = node.create_publisher(Point, "target", qos_profile("latched"))
        for k in range(8000):
            pub.publish(Point(x=math.nan if k % 2 else 1e9, y=1.0))
            time.sleep(1 / 660)
    elif kind == "obstacle_flood":
        pub = node.create_publisher(Point, "obstacle", qos_profile("latched", 10))
        pub.publish(Point(x=0.0, y=20.0, z=1e308))
        for _ in range(3000):
            a = rng.uniform(0, 2 * math.pi)
            pub.publish(Point(x=1000 * math.cos(a), y=1000 * math.sin(a), z=1.0))
            time.sleep(0.005)
    elif kind == "foreign_control":
        foreign_control(node, pause, replies)
    pause(2.5)   # servo_sim's next health status (1 Hz) carries the last refusals
    print(json.dumps({**{k: servo.get(k) for k in ("refused_source", "refused_out_of_range", "commands",
                                                    "refused_control")}, **replies}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def foreign_control(node, pause, replies: dict) -> None:
    """Targets, obstacles, clear_memory and a parameter write from a node that is no control source."""
    from geometry_msgs.msg import Point
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    from artforms_ros.ros.ros_contract import qos_profile

    pub_t = node.create_publisher(Point, "target", qos_profile("latched"))
    pub_o = node.create_publisher(Point, "obstacle", qos_profile("latched", 10))
    clear = node.create_client(Trigger, "artforms_prim/clear_memory")
    setp = node.create_client(SetParameters, "artforms_prim/set_parameters")
    replies.update(foreign_sent=0, foreign_accepted=0, foreign_refused=0, foreign_unanswered=0)
    end = time.monotonic() + 10.0
    while not (clear.service_is_ready() and setp.service_is_ready()) and time.monotonic() < end:
        pause(0.05)
    for k in range(10):
        pub_t.publish(Point(x=5.0 + 0.3 * k, y=20.0, z=1000.0 + k))
        pub_o.publish(Point(x=-4.7, y=1.7 + 0.1 * k, z=1.0))
        futs = [clear.call_async(Trigger.Request()),
                setp.call_async(SetParameters.Request(parameters=[Parameter("step_timeout", value=0.3).to_parameter_msg()]))]
        replies["foreign_sent"] += 2
        end = time.monotonic() + 1.0
        while not all(f.done() for f in futs) and time.monotonic() < end:
            pause(0.02)
        for f in futs:
            r = f.result() if f.done() else None
            ok = None if r is None else (r.success if hasattr(r, "success") else r.results[0].successful)
            replies["foreign_unanswered" if ok is None else "foreign_accepted" if ok else "foreign_refused"] += 1
        pause(max(0.0, end - time.monotonic()))


def campaign(kind: str, segments: int, tmp: Path, servo_params: dict | None = None) -> dict:
    import artforms_ros.run.launcher as launcher
    from artforms_ros.run.processes import node_env

    out = tmp / kind
    procs: list[subprocess.Popen] = []
    domain: list[int] = []
    choose = launcher.choose_domain

    def remember(d):
        r = choose(d)
        domain.append(r[0])
        return r

    def started(_nodes) -> None:
        if kind != "clean":
            procs.append(subprocess.Popen([sys.executable, __file__, "--forger", kind], env=node_env(domain[0]),
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))

    launcher.choose_domain = remember
    t0 = time.monotonic()
    try:
        res = launcher.run_hierarchy("seed_3joint_chained.yaml", segments=segments, record=False, out_dir=out,
                                     progress=False, on_started=started, timeout_s=900,
                                     node_params={"servo_sim": dict(servo_params or {})})
    finally:
        launcher.choose_domain = choose
        heard: dict = {}
        for p in procs:
            try:
                out_text, err_text = p.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
                out_text, err_text = p.communicate()
            if p.returncode != 0:   # a forger that did not run makes the campaign a clean run: say so
                raise SystemExit(f"{kind}: the forger exited with {p.returncode}: "
                                 f"{(err_text.strip().splitlines() or ['no output'])[-1]}")
            heard = json.loads(out_text.strip().splitlines()[-1])
    s, t = res.summary, res.task
    return {"kind": kind, "segments": s["segments"], "prim_completed": s["completed_segments"],
            "task_reached": t["reached"], "task_results": len(t["results"]),
            "metrics_rows": len((out / "metrics.csv").read_text().splitlines()) - 1,
            "postural_error_last_100": round(s["postural_error_last_100"], 3),
            "untrained_moves": s.get("untrained_moves"), "rejected_targets": s.get("rejected_targets"),
            "rejected_obstacles": s.get("rejected_obstacles"), "prim_refused_control": s.get("refused_control"),
            "obstacles_taken": s.get("obstacles"), "memory_vectors": s.get("memory_vectors"),
            "rejected_joint_states_out_of_range": s.get("joint_states_rejected_out_of_range"),
            "extra_publishers": s.get("extra_publishers"), "reissued_targets": t.get("reissued_targets"),
            "servo_refused_source": heard.get("refused_source"),
            "servo_refused_out_of_range": heard.get("refused_out_of_range"),
            "servo_refused_control": heard.get("refused_control"),
            **{k: v for k, v in heard.items() if k.startswith("foreign_")},
            "wall_s": round(time.monotonic() - t0, 1)}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # checked below, not by choices=: argparse (3.11) checks an empty nargs="*" against the choices
    # as one value and refused every call without KINDS, the forger's own included
    ap.add_argument("kinds", nargs="*", metavar="KIND", help=f"one of {', '.join(KINDS)} (default: all)")
    ap.add_argument("--segments", type=int, default=200)
    ap.add_argument("--command-sources", metavar="NODE[,NODE...]",
                    help="servo_sim's command_sources, comma-separated (default: its own; '*' executes every "
                         "publisher's commands, as before the check existed)")
    ap.add_argument("--forger", choices=KINDS[1:], help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    bad = [k for k in a.kinds if k not in KINDS]
    if bad:
        ap.error(f"unknown KIND {bad}; choose from {', '.join(KINDS)}")
    return a


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    if a.forger:
        forger(a.forger)
        return 0
    tmp = Path(tempfile.mkdtemp(prefix="artforms_faults_"))
    try:
        for kind in a.kinds or KINDS:
            servo = {"command_sources": a.command_sources.split(",")} if a.command_sources else {}
            print(json.dumps({**campaign(kind, a.segments, tmp, servo), **servo}), flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
