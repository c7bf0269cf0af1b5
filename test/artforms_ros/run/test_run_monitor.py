"""run.run_monitor: the progress display off a terminal, and the monitor relaying every progress
status of TASK in order."""

def test_progress_lines_off_a_terminal_come_by_time_in_order_and_end_with_the_true_count():
    """Off a terminal: a line every every_s seconds of the run (TASK's elapsed_s), in order, also
    when statuses in between never arrive; the last line says the true count, at the end of the
    run and when it is stopped early (it once said 0/300 after an interrupt)."""
    import io

    from artforms_ros.run.run_monitor import ProgressDisplay

    for missing in (set(), {10, 20, 150, 299}):
        buf = io.StringIO()
        d = ProgressDisplay(buf, every_s=10.0, bar=False)
        for k in range(1, 301):
            if k not in missing:
                d.update({"segments": k, "of": 300, "reached": k, "failed": 0, "elapsed_s": k * 0.1})
        d.close()
        lines = [ln for ln in buf.getvalue().splitlines() if "progress:" in ln]
        counts = [int(ln.split("progress: ")[1].split("/")[0]) for ln in lines]
        assert counts == sorted(counts) and counts[-1] == 300
        assert 3 <= len(lines) <= 4, lines                    # 30 s of run: ~10 s apart, not one per 10 segments
    buf = io.StringIO()
    d = ProgressDisplay(buf, every_s=10.0, bar=False)
    for k in range(1, 124):
        d.update({"segments": k, "of": 300, "reached": k, "failed": 0, "elapsed_s": k * 0.01})
    d.close()                                                 # stopped at 123 of 300 after 1.2 s
    assert buf.getvalue().splitlines()[-1].startswith("  progress: 123/300 segments")


def test_a_slow_segment_still_gets_a_progress_line_every_every_s_off_a_terminal():
    """TASK's periodic status (the same segment count, the run's time on): off a terminal a line
    every every_s seconds while one segment takes long (before, nothing until it ended); on a
    terminal the bar is not redrawn for it."""
    import io

    from artforms_ros.run.run_monitor import ProgressDisplay

    for bar, want in ((False, 4), (True, 1)):
        buf = io.StringIO()
        d = ProgressDisplay(buf, every_s=10.0, bar=bar)
        for t in range(0, 41):          # segment 2 of 5 running for 40 s, a status a second
            d.update({"segments": 2, "of": 5, "reached": 2, "failed": 0, "elapsed_s": 1.0 + t})
        text = buf.getvalue()
        assert text.count("2/5 segments") == want, text


def test_the_run_monitor_relays_every_progress_status_in_order(ros_context, ros_domain):
    """300 progress statuses of TASK published 2 ms apart (TASK sends one a segment; a segment
    takes tens of ms at the least): the monitor's drain gives all of them, in the order they were
    sent. (A burst beyond the topic's history depth, 200, is not held by DDS's keep-last history;
    the display's line at every multiple crossed covers a status lost so.)"""
    import time

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node

    from artforms_ros.core.contract import DIAGNOSTICS_TOPIC, StatusKind, status_name
    from artforms_ros.run.run_monitor import RunMonitor
    from artforms_ros.ros.diagnostics import diag_array, diag_status
    from artforms_ros.ros.ros_contract import qos

    mon = RunMonitor(ros_domain)
    node = Node("task_sim", context=ros_context)
    try:
        pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos(DIAGNOSTICS_TOPIC, 200))
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        got = []
        for k in range(1, 301):
            vals = {"segments": k, "of": 300, "reached": k, "failed": 0, "elapsed_s": 0.01 * k, "last_reason": ""}
            pub.publish(diag_array(node, [diag_status(status_name("task_sim", StatusKind.PROGRESS), vals)]))
            time.sleep(0.002)
            got += [int(p["segments"]) for p, _ in mon.drain()]
        while len(got) < 300 and time.monotonic() < deadline:
            got += [int(p["segments"]) for p, _ in mon.drain()]
            time.sleep(0.05)
        assert got == list(range(1, 301))
    finally:
        node.destroy_node()
        mon.close()
