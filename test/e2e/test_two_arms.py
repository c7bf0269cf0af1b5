"""Two arms in two namespaces on one ROS domain (separate processes, the default dynamic plant):
no /clock unless asked, every node's diagnostics on the one /diagnostics with a hardware_id of
its own (namespace + name), each TASK listening to its own PRIM only, both runs complete every
segment. A monitor node in this process (private context on the leased domain) watches."""

from __future__ import annotations

import json

import pytest

from ros_testing import spin_until

from artforms_ros.run.processes import NodeProcess, node_env
from artforms_ros.core.metrics import read_metric_rows

ARMS = ("/arm_left", "/arm_right")
SEGMENTS = 16
NODES = {"servo_sim": "servo_sim.servo_node", "artforms_prim": "artforms_ros.ros.prim_node",
         "task_sim": "task_sim.task_node"}


@pytest.mark.parametrize("clock_arm", [None, "/arm_left"])
def test_two_arms_in_two_namespaces_share_a_domain(ros_context, ros_domain, tmp_path, clock_arm):
    """``clock_arm``: the one arm whose servo_sim is asked for /clock (publish_clock), or none."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC
    from artforms_ros.ros.diagnostics import read_statuses
    from artforms_ros.ros.ros_contract import qos

    env = node_env(ros_domain)
    procs: dict[tuple[str, str], NodeProcess] = {}
    mon = Node("two_arm_monitor", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(mon)
    ids: dict[str, set[str]] = {}

    def on_diag(msg) -> None:
        for s in read_statuses(msg):
            ids.setdefault(s.hardware_id, set()).add(s.node)

    mon.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, qos(DIAGNOSTICS_TOPIC, 500))
    clocks: dict[bytes, str] = {}     # /clock publisher endpoints (gid) -> their node, once discovery names it
    try:
        for arm in ARMS:
            out = tmp_path / arm.strip("/")
            for name, module in NODES.items():
                params = {"__ns": arm, "output_dir": str(out)} if name != "servo_sim" else \
                    {"__ns": arm, "publish_clock": arm == clock_arm}
                if name == "task_sim":
                    # start_delay: let this test's monitor discover TASK before a fast run ends (TASK
                    # exits when done; statuses sent before the monitor matched it would be lost)
                    params.update(segments=SEGMENTS, start_delay=3.0)
                if name == "artforms_prim":
                    params["autosave_period"] = 0.0
                procs[arm, name] = NodeProcess(name, module, params, out / "logs" / f"{name}.log", env)

        def tasks_done() -> bool:
            for info in mon.get_publishers_info_by_topic("/clock"):
                name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                if "_UNKNOWN_" not in name or bytes(info.endpoint_gid) not in clocks:   # named later in discovery
                    clocks[bytes(info.endpoint_gid)] = name
            for (arm, name), p in procs.items():
                assert name == "task_sim" or p.alive(), f"{arm}/{name} died:\n{p.log_tail()}"
            return all(not procs[arm, "task_sim"].alive() for arm in ARMS)

        assert spin_until(ex, tasks_done, timeout=300.0, step=0.05), \
            {arm: procs[arm, "task_sim"].log_tail() for arm in ARMS}
        spin_until(ex, lambda: False, timeout=1.0, step=0.05)     # the last statuses
    finally:
        codes = {key: p.stop(grace_s=10.0) for key, p in procs.items()}
        ex.remove_node(mon)
        mon.destroy_node()
        ex.shutdown(timeout_sec=1.0)
    assert all(c == 0 for c in codes.values()), (codes, {k: p.log_tail() for k, p in procs.items()})
    # no /clock unless asked (publish_clock), and then the one arm's
    assert sorted(clocks.values()) == ([f"{clock_arm}/servo_sim"] if clock_arm else []), clocks
    # one hardware_id per node and namespace, each naming its node
    for arm in ARMS:
        for name in NODES:
            assert ids.get(f"{arm}/{name}") == {name}, sorted(ids)
    assert "" not in ids, ids[""]
    # both arms complete every segment, and each TASK counted its own PRIM's segments only
    for arm in ARMS:
        out = tmp_path / arm.strip("/")
        doc = json.loads((out / "task.json").read_text())
        assert doc["reached"] == SEGMENTS and doc["failed"] == 0, (arm, doc["results"])
        rows = read_metric_rows(out / "metrics.csv")
        assert len(rows) == SEGMENTS and all(r.completed for r in rows), (arm, [r.completed for r in rows])
        summary = json.loads((out / "summary.json").read_text())
        assert summary.get("extra_publishers", 0) == 0, (arm, summary)   # the arms do not cross
    for key, p in procs.items():
        text = p.log_path.read_text(errors="replace")
        assert "Traceback" not in text, (key, text[-3000:])
    print(f"two arms: {SEGMENTS}/{SEGMENTS} segments each; hardware_ids {sorted(ids)}; /clock publishers {len(clocks)}")
