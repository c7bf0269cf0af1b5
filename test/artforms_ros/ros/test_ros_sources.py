"""ros.ros_sources: commands executed and trained on only from their sources, control inputs taken
only from control_sources, in the in-process hierarchy (hierarchy_testing)."""

from __future__ import annotations

import time

import numpy as np
from hierarchy_testing import js

from geometry_msgs.msg import Point  # noqa: E402

from artforms_ros.core.contract import DEFAULT_CONTROL_SOURCES, TOOL_NODE_NAME  # noqa: E402
from artforms_ros.ros.ros_contract import qos  # noqa: E402


def test_forged_joint_commands_are_not_trained_on(ros):
    """Another program commands the arm while PRIM steps. With SERVO accepting any publisher
    (command_sources '*') the moves it caused do not follow PRIM's commands, so PRIM does not
    learn them (untrained_moves), and it still reaches its targets; with the default
    command_sources they are refused (refused_source) and cost nothing (test below)."""
    prim = ros.prim()
    servo = ros.servo(command_sources=["*"])
    task = ros.task(segments=20)
    hit = _run_with_forger(ros, prim, servo, task)
    assert task.done and len(hit) == 5, (task.state, task.results)
    assert prim.counts["untrained_moves"] >= 1, prim.counts
    assert prim.counts["steps"] == prim.planner.total_steps         # every trained step was PRIM's own
    # a forged jump early in learning may cost the segment it lands in and, through what PRIM
    # learned while that segment failed, the next one (seen once in ~10 runs on a loaded machine:
    # all five forgeries in segment 0, segments 0 and 1 abandoned); after that every segment is reached
    lost = [k for k, r in enumerate(task.results) if not r["reached"]]
    assert all(k <= h + 1 for k in lost for h in [min((h for h in hit if h <= k), default=-9)]), (lost, hit)
    assert all(r["reached"] for r in task.results[max(hit) + 2:]), (lost, hit, task.results)
    assert servo.counts["commands"] >= prim.planner.total_steps + 1


def test_forged_joint_commands_are_refused_by_default(ros):
    """The same forger with SERVO's default command_sources: each forged command is refused
    (refused_source), nothing moves that PRIM did not command (no untrained moves), every segment
    is reached, every step is trained on."""
    prim = ros.prim()
    servo = ros.servo()
    task = ros.task(segments=20)
    hit = _run_with_forger(ros, prim, servo, task)
    assert task.done and len(hit) == 5, (task.state, task.results)
    assert ros.spin_until(lambda: servo.counts["refused_source"] == 5, 2.0), servo.counts
    assert prim.counts["untrained_moves"] == 0, prim.counts
    assert sum(r["reached"] for r in task.results) == 20, task.results
    assert prim.counts["steps"] == prim.planner.total_steps         # every step was trained on


def test_control_inputs_are_taken_only_from_control_sources(ros, capfd):
    """A foreign node on the domain ('forger') sends a reachable target and an obstacle, calls
    clear_memory and sets a parameter: all refused, counted, logged once per source, the run's
    learning untouched and TASK's segments run as TASK counts them. The run's own TASK drives the
    run and 'artforms_tool' (the artforms tools' node) may clear and set once the forger's
    clients are gone."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from std_srvs.srv import Trigger

    from artforms_ros.ros.ros_contract import qos_profile

    own = list(DEFAULT_CONTROL_SOURCES)
    prim = ros.prim(control_sources=own)
    servo = ros.servo(control_sources=own)
    task = ros.task(segments=4, segment_timeout=20.0)
    forger = ros.add(Node("forger", context=ros.ctx))
    tool = ros.add(Node(TOOL_NODE_NAME, context=ros.ctx))
    assert ros.spin_until(lambda: prim.stepper.seg_index >= 1, 20.0), task.state
    pub_t = forger.create_publisher(Point, "target", qos("target"))
    pub_o = forger.create_publisher(Point, "obstacle", qos_profile("latched", 10))
    assert ros.spin_until(lambda: pub_t.get_subscription_count() >= 1 and pub_o.get_subscription_count() >= 2)
    for _ in range(3):                                   # a flood: counted each time, logged once
        pub_t.publish(Point(x=5.0, y=20.0, z=999.0))
    pub_o.publish(Point(x=-4.7, y=1.7, z=1.0))
    assert ros.spin_until(lambda: prim.control.book.by_input.get("target message", 0) >= 3
                          and prim.control.book.by_input.get("obstacle message", 0) >= 1
                          and servo.control.book.by_input.get("obstacle message", 0) >= 1, 5.0), \
        (prim.control.book.by_input, servo.control.book.by_input, prim.control.held)
    assert prim.obstacles == [] and servo._obstacles == []

    def call(node, name):
        cli = node.create_client(Trigger, f"artforms_prim/{name}")
        assert ros.spin_until(cli.service_is_ready, 5.0)
        fut = cli.call_async(Trigger.Request())
        assert ros.spin_until(fut.done, 15.0)
        return fut.result(), cli

    vectors = prim.planner.ltm.memory_vectors()
    assert vectors > 0
    # what the memory holds right after each clear that is executed (the run goes on learning
    # meanwhile: by the time the reply is read a step may have trained again)
    cleared: list[int] = []
    ltm_clear = prim.planner.ltm.clear

    def spied_clear() -> None:
        ltm_clear()
        cleared.append(prim.planner.ltm.memory_vectors())

    prim.planner.ltm.clear = spied_clear
    r, cli = call(forger, "clear_memory")
    assert not r.success and "/forger" in r.message and "control_sources" in r.message, r.message
    assert prim.planner.ltm.memory_vectors() >= vectors and cleared == []  # not cleared
    pc = AsyncParameterClient(forger, "artforms_prim")
    assert ros.spin_until(pc.services_are_ready, 5.0)
    fut = pc.set_parameters([Parameter("step_timeout", value=0.3)])
    assert ros.spin_until(fut.done, 5.0)
    res = fut.result().results[0]
    assert not res.successful and "/forger" in res.reason and prim.p["step_timeout"] == 0.25, res.reason
    fut = pc.get_parameters(["step_timeout"])                              # reading stays open
    assert ros.spin_until(fut.done, 5.0) and fut.result().values[0].double_value == 0.25
    # while the forger's client is on clear_memory, nobody's request is executed (it cannot be told apart)
    r, tool_cli = call(tool, "clear_memory")
    assert not r.success and "/forger" in r.message
    ros.remove(forger)                                                     # the forger leaves
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        fut = tool_cli.call_async(Trigger.Request())
        assert ros.spin_until(fut.done, 5.0)
        if fut.result().success:
            break
        ros.spin_for(0.2)
    assert fut.result().success and cleared == [0], (fut.result().message, cleared)
    tpc = AsyncParameterClient(tool, "artforms_prim")
    assert ros.spin_until(tpc.services_are_ready, 5.0)
    fut = tpc.set_parameters([Parameter("step_timeout", value=0.3)])
    assert ros.spin_until(fut.done, 5.0) and fut.result().results[0].successful, fut.result().results[0].reason
    assert prim.p["step_timeout"] == 0.3
    assert ros.spin_until(lambda: task.done, 60.0), (task.state, task.results)
    assert prim.counts["refused_control"] >= 6 and servo.counts["refused_control"] >= 1
    ros.remove(prim)                                                       # ends its open segment
    assert len(task.results) == 4 and len(prim.metrics.rows) == 4, (task.results, len(prim.metrics.rows))
    err = capfd.readouterr().err
    assert err.count("target message refused: it comes from /forger") == 1, err


def _run_with_forger(ros, prim, servo, task, forgeries=5):
    """Spin until TASK is done, sending ``forgeries`` in-range joint_commands from the test's own
    node (not a command source) while a planning step of PRIM's is in flight, 0.1 s apart.

    Each forgery is delivered deterministically: SERVO alone is spun (on an executor of its own)
    until it has handled the forged message, so the arm ends where the forger sent it before PRIM
    sees the outcome of its step. Left to one shared executor, the forged command may land
    between two steps instead (then PRIM's next step simply starts from there), and whether any
    lands inside a step would depend on the machine's speed. Returns the segments (TASK's
    results index) each forgery landed in."""
    import time

    from rclpy.executors import SingleThreadedExecutor

    from artforms_ros.core.stepper import PendingKind

    handled: list = []      # what SERVO did with each joint_command: ("taken", positions) or ("refused", None)
    take, refuse = servo.commands.take, servo.commands.refuse
    servo.commands.take = lambda m: (handled.append(("taken", list(m.position))), take(m))
    servo.commands.refuse = lambda v: (handled.append(("refused", None)), refuse(v))
    forged = 0
    hit: list[int] = []
    deadline = time.monotonic() + 60
    next_forge = time.monotonic() + 0.1
    while not task.done and time.monotonic() < deadline:
        pend = prim.stepper.pending
        if (time.monotonic() >= next_forge and forged < forgeries and task.state == "reaching"
                and pend is not None and pend.kind is PendingKind.STEP):
            msg = js(["joint_1", "joint_2", "joint_3"], np.radians([60.0, 150.0, 100.0 + 10 * forged]))
            ros.executor.remove_node(servo)
            alone = SingleThreadedExecutor(context=ros.ctx)
            alone.add_node(servo)
            try:
                n0 = len(handled)
                ros.pub_cmd.publish(msg)
                until = time.monotonic() + 5.0
                while time.monotonic() < until and not any(h == ("taken", list(msg.position)) or h[0] == "refused"
                                                           for h in handled[n0:]):
                    alone.spin_once(timeout_sec=0.01)
            finally:
                alone.remove_node(servo)
                alone.shutdown(timeout_sec=1.0)
                ros.executor.add_node(servo)
            forged += 1
            hit.append(task.plan.segment)
            next_forge = time.monotonic() + 0.1
        ros.executor.spin_once(timeout_sec=0.002)
    return hit
