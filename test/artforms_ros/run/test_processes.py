"""run.processes: a node process killed while it starts is reported with its signal and its log."""

def test_a_node_killed_while_starting_is_reported_with_its_signal_and_its_log(tmp_path):
    """A node SIGKILLed before it wrote anything: the report says it was killed, by what, and that
    its log is empty (the launcher's own first line names what was started); a node that wrote
    lines before dying shows them."""
    import signal
    import sys

    from artforms_ros.run.processes import NodeProcess, exit_text

    import os
    import time

    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    script = tmp_path / "slow.py"
    script.write_text("import time, sys\ntime.sleep(30)\n")
    q = NodeProcess("slow", "slow", {}, tmp_path / "slow.log", {**env, "PYTHONPATH": str(tmp_path)},
                    python=sys.executable)
    q.kill()
    assert q.ended() == "was killed by SIGKILL (signal 9)" and exit_text(-signal.SIGTERM).startswith("was killed by SIGTERM")
    tail = q.log_tail()
    assert "wrote nothing" in tail and str(q.log_path) in tail, tail
    assert q.log_path.read_text().startswith("[launcher] slow: ")
    talk = tmp_path / "talk.py"
    talk.write_text("import time\nprint('loading the memory', flush=True)\ntime.sleep(30)\n")
    r = NodeProcess("talk", "talk", {}, tmp_path / "talk.log", {**env, "PYTHONPATH": str(tmp_path)},
                    python=sys.executable)
    deadline = time.monotonic() + 20
    while "loading the memory" not in r.log_path.read_text() and time.monotonic() < deadline:
        time.sleep(0.05)
    r.kill()
    assert "loading the memory" in r.log_tail() and "wrote nothing" not in r.log_tail()
    assert exit_text(2) == "exited with code 2" and exit_text(None) == "is still running"
    for proc in (q, r):
        proc.stop(grace_s=0.1, term_s=0.1)
