"""Fault campaigns against a running `artforms run` (localhost, a leased domain of its own).

    .venv/bin/python scripts/fault_campaign.py [--segments 200] [KIND ...]

KIND: clean | forged_cmd | forged_state | target_flood | obstacle_flood (default: all). For each,
a run of the default 3-joint configuration with an independent rclpy process (the "forger")
publishing on the run's domain from 3 s in:

* forged_cmd: 20 joint_commands, one a second, 5 of them 1e308, the others random postures;
* forged_state: 40 finite joint_states, two a second, some 1e308 rad;
* target_flood: 8000 invalid targets (NaN or 1e9 lu away) at ~660/s;
* obstacle_flood: one obstacle of radius 1e308, then 3000 obstacles 1000 lu away.

Prints one JSON line per run: segments, PRIM's completed count, TASK's reached count and its
results, metrics.csv rows, postural error over the last 100 segments, and the counters of the
defences (untrained moves, rejected targets / obstacles / joint states, extra publishers,
re-issued targets). Output directories go to a temporary directory, removed afterwards.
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

KINDS = ("clean", "forged_cmd", "forged_state", "target_flood", "obstacle_flood")


def forger(kind: str) -> None:
    """The forging process (ROS_DOMAIN_ID from the environment)."""
    import rclpy
    from geometry_msgs.msg import Point
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from artforms_ros.ros_contract import qos_profile

    rclpy.init()
    node = Node("forger")
    rng = random.Random(1)
    names = ["joint_1", "joint_2", "joint_3"]
    time.sleep(3.0)
    if kind in ("forged_cmd", "forged_state"):
        topic, count, period, every = (("joint_command", 20, 1.0, 4) if kind == "forged_cmd"
                                       else ("joint_states", 40, 0.5, 5))
        pub = node.create_publisher(JointState, topic, qos_profile("reliable"))
        for k in range(count):
            first = 1e308 if k % every == 0 else rng.uniform(0.3, 3.5)
            pub.publish(JointState(name=names, position=[first, rng.uniform(0.3, 3.5), rng.uniform(0.3, 3.5)]))
            time.sleep(period)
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
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()


def campaign(kind: str, segments: int, tmp: Path) -> dict:
    import artforms_ros.launcher as launcher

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
            procs.append(subprocess.Popen([sys.executable, __file__, "--forger", kind], env=launcher.node_env(domain[0]),
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    launcher.choose_domain = remember
    t0 = time.monotonic()
    try:
        res = launcher.run_hierarchy("seed_3joint_chained.yaml", segments=segments, record=False, out_dir=out,
                                     progress=False, on_started=started, timeout_s=900)
    finally:
        launcher.choose_domain = choose
        for p in procs:
            try:
                p.wait(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
    s, t = res.summary, res.task
    return {"kind": kind, "segments": s["segments"], "prim_completed": s["completed_segments"],
            "task_reached": t["reached"], "task_results": len(t["results"]),
            "metrics_rows": len((out / "metrics.csv").read_text().splitlines()) - 1,
            "postural_error_last_100": round(s["postural_error_last_100"], 3),
            "untrained_moves": s.get("untrained_moves"), "rejected_targets": s.get("rejected_targets"),
            "rejected_obstacles": s.get("rejected_obstacles"),
            "rejected_joint_states_out_of_range": s.get("joint_states_rejected_out_of_range"),
            "extra_publishers": s.get("extra_publishers"), "reissued_targets": t.get("reissued_targets"),
            "wall_s": round(time.monotonic() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kinds", nargs="*", choices=KINDS, default=list(KINDS))
    ap.add_argument("--segments", type=int, default=200)
    ap.add_argument("--forger", choices=KINDS[1:], help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.forger:
        forger(a.forger)
        return 0
    tmp = Path(tempfile.mkdtemp(prefix="artforms_faults_"))
    try:
        for kind in a.kinds or KINDS:
            print(json.dumps(campaign(kind, a.segments, tmp)), flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
