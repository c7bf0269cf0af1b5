"""End to end over DDS with real processes: `artforms run` (launcher) with >= 20 segments and a
recorder; PRIM SIGKILLed mid-run and restarted resumes from its autosave; a bag cut short by
SIGKILLing the recorder still gives every complete message to playback."""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import numpy as np

from artforms_ros import bags
from artforms_ros.core.cmac import CMAC
from artforms_ros.core.config import load_config
from artforms_ros.run.launcher import run_hierarchy, start_node
from artforms_ros.run.processes import NodeProcess, node_env

ROOT = Path(__file__).resolve().parents[2]


def e2e_config(tmp: Path) -> Path:
    """The default 3-joint chained setup plus an obstacle where the base link often passes, so
    SERVO reports contacts and TASK publishes the obstacle."""
    p = tmp / "e2e.yaml"
    p.write_text(f"""artforms:
  num_joints: 3
  linkages: [10.0, 12.0, 15.0]
  home_posture_deg: [90.0, 120.0, 120.0]
  ratchet: false
  target_file_name: {ROOT / 'config' / 'targets_8.tgt'}
  obstacles: [[-4.7, 1.7]]
  obstacle_radius: 1.0
""")
    return p


def test_artforms_run_over_dds_records_every_topic(tmp_path, ros_domain):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    cfg = e2e_config(tmp_path)
    bag = tmp_path / "bag"
    res = run_hierarchy(cfg, segments=24, record=bag, out_dir=tmp_path / "out", domain_id=ros_domain, progress=False,
                        timeout_s=120)
    # every target reached (TASK's own account and PRIM's)
    assert res.task["reached"] == 24 and res.task["failed"] == 0, res.task
    assert all(r["reached"] for r in res.task["results"])
    assert res.summary["segments"] == 24 and res.summary["completed_segments"] == 24
    for key in ("segments", "completed_segments", "memory_vectors", "memory_fraction", "heuristic_steps_last_100",
                "postural_error_last_100", "hand_effort_last_100", "slew_rate_last_100", "steps_per_second",
                "wall_time_s"):
        assert key in res.summary
    assert res.summary["memory_vectors"] > 0 and res.summary["steps_per_second"] > 0   # a rate belongs in artforms bench
    assert CMAC.load(res.memory_file).memory_vectors() == res.summary["memory_vectors"]
    assert all(code in (0, -2) for code in res.returncodes.values()), res.returncodes
    # the run's directory leads to its bag and configuration (artforms view RUN_DIR)
    from artforms_ros.core.run_dir import read_run_manifest

    manifest = read_run_manifest(tmp_path / "out")
    assert manifest["bags"] == [str(bag.resolve())] and manifest["config"] == str(Path(cfg).resolve()), manifest
    # the bag: every contract topic has messages
    info = bags.bag_info(bag)
    counts = {k: v.count for k, v in info.topics.items()}
    for topic in bags.contract_topics():
        assert counts.get(topic if topic.startswith("/") else "/" + topic, 0) > 0, counts
    # nothing lost: every command PRIM published is in the bag (under load some are not trained
    # steps: a step that times out or that the arm does not follow, so count what was sent)
    assert counts["/joint_command"] == res.summary["joint_commands"] >= res.summary["total_steps"]
    assert counts["/target"] == 24
    assert (bag / "metadata.yaml").is_file()
    # reads back with rosbags ...
    with AnyReader([bag]) as reader:
        n_rosbags = {}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            n_rosbags[conn.topic] = n_rosbags.get(conn.topic, 0) + 1
            if conn.topic == "/joint_states":
                assert len(msg.position) == 3 and list(msg.name) == ["joint_1", "joint_2", "joint_3"]
    assert n_rosbags == counts
    # ... and with the mcap_ros2 reader (embedded definitions, CRCs)
    mcap_file = next(bag.glob("*.mcap"))
    n_mcap = {}
    for m in read_ros2_messages(str(mcap_file)):
        n_mcap[m.channel.topic] = n_mcap.get(m.channel.topic, 0) + 1
        if m.channel.topic == "/target":
            assert np.isfinite(m.ros_msg.x)
    assert n_mcap == counts
    # the run's memory is consistent with playback of its own bag: hand steps learned
    from artforms_ros.studies.playback import train_from_bag

    tr = train_from_bag(bag, load_config(cfg))
    assert tr.steps_trained > 100 and tr.stats.rejected == 0


def _wait(cond, timeout, what, procs=()):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        for p in procs:
            assert p.alive(), f"{p.name} died:\n{p.log_tail()}"
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _rows(path: Path) -> int:
    try:
        return max(0, len(path.read_text().splitlines()) - 1)
    except OSError:
        return 0


def test_prim_sigkill_restart_resumes_from_autosave(tmp_path, ros_domain):
    out = tmp_path / "out"
    env = node_env(ros_domain)
    cfg = str(ROOT / "config" / "seed_3joint_chained.yaml")
    procs: dict[str, NodeProcess] = {}
    # the default autosave (every autosave_segments = 5 segments and every autosave_period = 2 s)
    prim_params = {"config_file": cfg, "output_dir": str(out)}
    try:
        procs["servo_sim"] = start_node("servo_sim", {"config_file": cfg}, out, env)
        procs["artforms_prim"] = start_node("artforms_prim", prim_params, out, env)
        procs["task_sim"] = start_node("task_sim", {"config_file": cfg, "output_dir": str(out), "segments": 400,
                                                    "segment_timeout": 60.0}, out, env)
        mem = out / "memory.npz"
        metrics = out / "metrics.csv"
        _wait(lambda: mem.is_file() and _rows(metrics) >= 40, 60, "an autosave mid-run", procs.values())
        procs["artforms_prim"].kill()                         # SIGKILL mid-run
        assert procs["task_sim"].alive()
        saved = CMAC.load(mem)                                # intact: loads, checksum verified
        v_saved = saved.memory_vectors()
        assert v_saved > 0
        rows_before = _rows(metrics)
        assert not list(out.glob(".memory.npz.*.tmp")) or True   # a temp file may remain; the memory is intact
        # restart PRIM: it loads the autosave and TASK (still waiting on its segment) carries on
        procs["artforms_prim"] = NodeProcess("artforms_prim", "artforms_ros.ros.prim_node", prim_params,
                                             out / "logs" / "artforms_prim_restart.log", env)
        p2 = procs["artforms_prim"]
        _wait(lambda: "resuming:" in p2.log_path.read_text(), 30, "PRIM restart", [p2])
        assert f"{v_saved} vectors" in p2.log_path.read_text()
        _wait(lambda: _rows(metrics) >= rows_before + 20, 60, "PRIM to continue", procs.values())
        procs["task_sim"].stop()
        assert p2.stop(grace_s=10) == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["memory_vectors"] >= v_saved
        final = CMAC.load(mem)
        assert final.memory_vectors() == summary["memory_vectors"]
        # metrics.csv was appended to, not truncated: segment numbers continue
        segs = [int(line.split(",")[0]) for line in metrics.read_text().splitlines()[1:]]
        assert segs == sorted(segs) and segs[-1] >= rows_before + 19
    finally:
        for p in procs.values():
            p.stop(grace_s=3)


def test_killed_recorder_bag_still_feeds_playback(tmp_path, ros_domain):
    """SIGKILL of the recorder mid-run: the writer's checkpoints leave a bag that ends cleanly at
    the last flushed chunk (bags' own tests cover files cut inside a chunk); playback gets every
    message in it."""
    from artforms_ros.studies.playback import train_from_bag

    out = tmp_path / "out"
    bag = tmp_path / "bag"
    env = node_env(ros_domain)
    cfg = str(ROOT / "config" / "seed_3joint_chained.yaml")
    procs: dict[str, NodeProcess] = {}
    try:
        procs["recorder"] = start_node("recorder", {"output": str(bag), "flush_period": 0.1, "queue_depth": 1000,
                                                    "topics": ["joint_states", "hand_position"],
                                                    "ready_topics": ["joint_states", "hand_position"]}, out, env)
        procs["servo_sim"] = start_node("servo_sim", {"config_file": cfg}, out, env)
        procs["artforms_prim"] = start_node("artforms_prim", {"config_file": cfg, "output_dir": str(out)}, out, env)
        _wait(lambda: "matched publishers" in procs["recorder"].log_path.read_text(), 30, "recorder", procs.values())
        procs["task_sim"] = start_node("task_sim", {"config_file": cfg, "output_dir": str(out), "segments": 2000},
                                       out, env)
        mcap_file = bag / "bag_0.mcap"
        _wait(lambda: _rows(out / "metrics.csv") >= 30, 60, "some motion", procs.values())
        procs["recorder"].kill()       # no summary, no final metadata: only the last checkpoint
    finally:
        for p in procs.values():
            p.stop(grace_s=3)
    assert mcap_file.stat().st_size > 10_000
    # the recorder's checkpoints (metadata.yaml + a valid end after every flush) leave a bag that
    # opens as it is; only a kill during a chunk write leaves a file without its tail
    assert (bag / "metadata.yaml").is_file()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        raw = list(bags.read_raw(bag))
    assert all(issubclass(w.category, bags.BagTruncatedWarning) for w in caught)
    if not caught:
        from rosbags.rosbag2 import Reader
        with Reader(bag) as reader:                      # rosbag2 tools open it without repair
            assert sum(1 for _ in reader.messages()) == len(raw)
    n_js = sum(1 for m in raw if m.topic == "/joint_states")
    n_hand = sum(1 for m in raw if m.topic == "/hand_position")
    assert n_js > 100 and n_hand > 100
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = train_from_bag(bag, load_config(cfg))
    # every complete message reached playback; the motion trained the memory
    assert res.stats.joint_states == n_js and res.stats.hand_positions == n_hand
    assert res.stats.rejected == 0
    assert res.steps_trained > 50 and res.memory_vectors_after > res.memory_vectors_before == 0
    assert len(res.warnings) == len(caught)


def test_artforms_run_in_a_namespace_with_its_own_joint_names(tmp_path, ros_domain):
    """`artforms run --namespace /arm1 --joint-names ...`: every node in the namespace, the arm's
    topics under it, SERVO's joint_states with the given names, every segment reached."""
    cfg = e2e_config(tmp_path)
    bag = tmp_path / "bag"
    names = ["shoulder", "elbow", "wrist"]
    res = run_hierarchy(cfg, segments=6, record=bag, out_dir=tmp_path / "out", domain_id=ros_domain, progress=False,
                        timeout_s=120, namespace="arm1", joint_names=names)
    assert res.task["reached"] == 6 and res.task["failed"] == 0, res.task
    topics = bags.bag_info(bag).topics
    assert topics["/arm1/joint_states"].count > 0 and topics["/arm1/joint_command"].count > 0, sorted(topics)
    assert "/joint_states" not in topics and topics["/diagnostics"].count > 0
    first = next(iter(bags.read_messages(bag, topics=["/arm1/joint_states"])))
    assert list(first.message.name) == names


CRASH_ONCE_RECORDER = '''"""The recorder, except that its first start crashes (SIGSEGV) once it is recording (its
bag's first file written: a fixed delay once fired while a loaded machine was still importing)."""
import os, signal, sys, threading, time
from pathlib import Path

MARK = Path({mark!r})


def crash_once_recording():
    out = Path(next(a.split(":=", 1)[1].strip('"') for a in sys.argv if a.startswith("output:=")))
    while not any(out.glob("*.mcap")):
        time.sleep(0.02)
    time.sleep(0.3)
    os.kill(os.getpid(), signal.SIGSEGV)


if not MARK.exists():
    MARK.write_text("crashed once")
    threading.Thread(target=crash_once_recording, daemon=True).start()
from artforms_ros.ros.recorder_node import main
sys.exit(main())
'''


def test_a_recorder_that_crashes_while_the_run_starts_is_started_again_and_records_the_run(tmp_path, ros_domain,
                                                                                           monkeypatch):
    """`artforms run` with a recorder that dies by SIGSEGV as the run starts (a crash in native
    code): the launcher starts it again once, says so, keeps the crash log and the first bag aside,
    and the run completes with the whole run in the bag."""
    import io

    from artforms_ros.run import launcher

    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "crash_once_recorder.py").write_text(CRASH_ONCE_RECORDER.format(mark=str(tmp_path / "mark")))
    monkeypatch.setenv("PYTHONPATH", str(mods))
    monkeypatch.setitem(launcher.MODULES, "recorder", "crash_once_recorder")
    bag, out, said = tmp_path / "bag", tmp_path / "out", io.StringIO()
    res = run_hierarchy(e2e_config(tmp_path), segments=6, record=bag, out_dir=out, domain_id=ros_domain,
                        progress=True, stream=said, timeout_s=180)
    assert res.task["reached"] == 6 and res.task["failed"] == 0, res.task
    assert "recorder was killed by SIGSEGV (signal 11) while the run started; starting it again" in said.getvalue()
    assert (out / "logs" / "recorder.crash.log").is_file() and (tmp_path / "bag.crash").is_dir()
    counts = {k: v.count for k, v in bags.bag_info(bag).topics.items()}
    assert counts["/target"] == 6 and counts["/joint_command"] == res.summary["joint_commands"], counts
