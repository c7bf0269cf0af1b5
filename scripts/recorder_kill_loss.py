"""How much a SIGKILLed recorder loses: publish JointState at ~100 Hz to a recorder process,
SIGKILL it at a random moment 2-3 s in, and count the messages sent before the kill that are not
in the bag. Each round has a namespace and a publishing participant of its own: a reliable
writer that still holds a SIGKILLed reader (until its lease expires) delivers late to the next
one, which would be counted as the next recorder's loss.

    .venv/bin/python scripts/recorder_kill_loss.py [--rounds 8] [--flush-period S]

Prints one JSON line: the flush period, the messages lost per kill and the same in seconds of
publishing. Without --flush-period the recorder runs with its own default.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--flush-period", type=float, default=None, help="the recorder's flush_period (default: its own)")
    a = ap.parse_args(argv)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from artforms_ros import bags
    from artforms_ros.run.processes import node_env
    from artforms_ros.ros.ros_contract import qos_profile
    from artforms_ros.ros.ros_domain import lease_domain, localhost_context

    lease = lease_domain()
    env = {**node_env(lease.domain_id), "PYTHONUNBUFFERED": "1"}
    rng = random.Random(0)
    lost: list[int] = []
    rate: list[float] = []
    tmp = Path(tempfile.mkdtemp(prefix="artforms_recorder_loss_"))
    try:
        for k in range(a.rounds):
            out = tmp / f"bag{k}"
            ctx = localhost_context(lease.domain_id)
            node = Node("recorder_loss_publisher", context=ctx)
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            pub = node.create_publisher(JointState, f"/r{k}/joint_states", qos_profile("reliable"))
            argv_ = [sys.executable, "-m", "artforms_ros.ros.recorder_node", "--ros-args", "-r", f"__ns:=/r{k}",
                     "-p", f"output:={out}", "-p", "topics:=['joint_states']"]
            if a.flush_period is not None:
                argv_ += ["-p", f"flush_period:={a.flush_period}"]
            p = subprocess.Popen(argv_, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            try:
                end = time.monotonic() + 20
                while (pub.get_subscription_count() == 0 or not list(out.glob("*.mcap"))) and time.monotonic() < end:
                    ex.spin_once(timeout_sec=0.05)
                time.sleep(0.5)
                t0 = time.monotonic()
                t_kill = t0 + 2.0 + rng.uniform(0.0, 1.0)
                sent = 0
                while time.monotonic() < t_kill:
                    pub.publish(JointState(name=["a"], position=[float(sent)]))
                    sent += 1
                    time.sleep(0.01)
                p.send_signal(signal.SIGKILL)
                p.wait()
            finally:
                if p.poll() is None:
                    p.kill()
                    p.wait()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                files = list(out.glob("*.mcap"))
                got = sum(1 for _ in bags.read_raw(files[0])) if files else 0
            lost.append(sent - got)
            rate.append(sent / (t_kill - t0))
            ex.shutdown(timeout_sec=1.0)
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
    finally:
        lease.release()
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    hz = sum(rate) / len(rate) if rate else float("nan")
    print(json.dumps({"flush_period": a.flush_period if a.flush_period is not None else "default",
                      "publish_hz": round(hz, 1), "lost_per_kill": lost,
                      "lost_s": [round(x / hz, 2) for x in lost]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
