"""Node parameters: declared from config.SCHEMA with descriptors, loaded from config/*.yaml,
validated at start-up; unknown or nonsensical parameters fail start-up clearly."""

from __future__ import annotations

import os
import subprocess
import time
import sys
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from artforms_ros.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture()
def ctx(ros_context):
    return ros_context


def _env():
    # ROS_DOMAIN_ID: the test's leased domain (the ros_domain fixture sets it)
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONPATH=str(ROOT))


MODULES = {"artforms_prim": "artforms_ros.ros.prim_node", "servo_sim": "servo_sim.servo_node",
           "task_sim": "task_sim.task_node"}


def _start(module, *ros_args, cwd):
    return subprocess.Popen([sys.executable, "-m", module, "--ros-args", *ros_args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, env=_env(), cwd=cwd, text=True, start_new_session=True)


def _finish(p, timeout=60):
    try:
        out, _ = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, 9)
            p.wait()
    return p.returncode, out


def test_unknown_parameter_fails_startup_clearly(tmp_path, ros_domain):
    procs = {name: _start(mod, "-p", "bogus_param:=1", "-p", "output_dir:=" + str(tmp_path), cwd=tmp_path)
             if name != "servo_sim" else _start(mod, "-p", "bogus_param:=1", cwd=tmp_path)
             for name, mod in MODULES.items()}
    for name, p in procs.items():
        rc, out = _finish(p)
        assert rc == 2, f"{name}: rc {rc}\n{out}"
        assert "FATAL" in out and "unknown parameter(s) ['bogus_param']" in out, out


def test_bad_values_fail_startup_naming_the_parameter(tmp_path, ros_domain):
    cases = [("servo_sim", ["-p", "acura:=-1.0"], "acura"),
             ("servo_sim", ["-p", "linkages:=[10.0, 12.0]"], "linkages"),
             ("task_sim", ["-p", "config_file:=no_such_config.yaml"], "no_such_config"),
             ("artforms_prim", ["-p", "step_timeout:=-2.0", "-p", f"output_dir:={tmp_path}"], "step_timeout"),
             ("servo_sim", ["-p", "num_joints:=three"], "num_joints")]
    procs = [(name, want, _start(MODULES[name], *args, cwd=tmp_path)) for name, args, want in cases]
    for name, want, p in procs:
        rc, out = _finish(p)
        assert rc == 2, f"{name} {want}: rc {rc}\n{out}"
        assert "FATAL" in out and want in out, out


def test_descriptors_overrides_and_runtime_changes(ctx, tmp_path):
    from artforms_ros.core.planner import F_ETA
    from artforms_ros.ros.prim_node import PrimNode

    node = PrimNode(context=ctx, parameter_overrides=[
        Parameter("output_dir", value=str(tmp_path)), Parameter("acura", value=2),   # int for a double: accepted
        Parameter("targets", value=[9.0, 22.0, -9.0, 22.0]), Parameter("autosave_period", value=0.0)])
    try:
        assert node.cfg["acura"] == 2.0 and node.get_parameter("acura").value == 2.0
        assert node.cfg["targets"] == [[9.0, 22.0], [-9.0, 22.0]] and node.cfg["target_file_name"] == ""
        assert node.cfg["linkages"] == [10.0, 12.0, 15.0]      # from the default config file
        d = node.describe_parameter("memsize")
        assert d.read_only and "vectors" in d.description
        d = node.describe_parameter("acura")
        assert not d.read_only and d.floating_point_range[0].from_value == pytest.approx(1e-6)
        assert "ARM.INI: acura" in d.description and "[lu]" in d.description
        assert node.describe_parameter("heuristic_mode").additional_constraints.startswith("one of")
        assert node.set_parameters([Parameter("eta", value=0.25)])[0].successful
        assert node.planner.fp[F_ETA] == 0.25
        assert not node.set_parameters([Parameter("memsize", value=10)])[0].successful      # read-only
        r = node.set_parameters([Parameter("agc_low", value=5.0)])[0]                         # > agc_high
        assert not r.successful and "agc_low" in r.reason
        r = node.set_parameters([Parameter("output_dir", value="/elsewhere")])[0]
        assert not r.successful and "start-up" in r.reason
    finally:
        node.on_shutdown()
        node.destroy_node()


def test_in_process_bad_config_raises_config_error(ctx, tmp_path):
    from servo_sim.servo_node import ServoNode

    with pytest.raises(ConfigError, match="linkages"):
        ServoNode(context=ctx, parameter_overrides=[Parameter("linkages", value=[1.0, 2.0])])
    with pytest.raises(ConfigError, match="joint_names"):
        ServoNode(context=ctx, parameter_overrides=[Parameter("joint_names", value=["a", "a", "b"])])
    with pytest.raises(ConfigError, match="acura"):
        ServoNode(context=ctx, parameter_overrides=[Parameter("acura", value="far")])


def test_refused_atomic_set_changes_nothing_and_use_sim_time_is_start_up_only(ctx, tmp_path):
    from task_sim.task_node import TaskNode

    task = TaskNode(context=ctx, parameter_overrides=[Parameter("output_dir", value=str(tmp_path)),
                                                      Parameter("exit_when_done", value=False)])
    try:
        before = task.p["segment_timeout"]
        r = task.set_parameters_atomically([Parameter("segment_timeout", value=0.01),
                                            Parameter("segments", value=5)])         # segments: start-up only
        assert not r.successful and "segments" in r.reason
        assert task.p["segment_timeout"] == before == task.get_parameter("segment_timeout").value
        # a set that refuses in the configuration part changes the node part neither
        r = task.set_parameters_atomically([Parameter("segment_timeout", value=0.01),
                                            Parameter("acura", value=0.5)])          # no apply for TASK
        assert not r.successful and task.p["segment_timeout"] == before
        assert task.set_parameters_atomically([Parameter("segment_timeout", value=12.0)]).successful
        assert task.p["segment_timeout"] == 12.0
        r = task.set_parameters([Parameter("use_sim_time", value=True)])[0]
        assert not r.successful and "start-up" in r.reason
        assert task.get_parameter("use_sim_time").value is False
    finally:
        task.destroy_node()


def test_guard_parameters_for_a_node_without_the_schema(ctx):
    from rclpy.node import Node

    from artforms_ros.ros.ros_params import guard_parameters

    node = Node("guarded", context=ctx)
    try:
        node.declare_parameter("flush_period", 1.0)
        node.declare_parameter("output", "x")
        seen = []

        def positive(v):
            if not v > 0:
                raise ConfigError(f"flush_period must be > 0, got {v}")
            return float(v)

        guard_parameters(node, {"flush_period": positive}, seen.append)
        assert not node.set_parameters([Parameter("output", value="y")])[0].successful      # start-up only
        r = node.set_parameters_atomically([Parameter("flush_period", value=2.0), Parameter("output", value="y")])
        assert not r.successful and seen == [] and node.get_parameter("flush_period").value == 1.0
        assert not node.set_parameters([Parameter("flush_period", value=-1.0)])[0].successful
        assert node.set_parameters([Parameter("flush_period", value=2.0)])[0].successful
        assert seen == [{"flush_period": 2.0}]
        assert not node.set_parameters([Parameter("use_sim_time", value=True)])[0].successful
    finally:
        node.destroy_node()


def test_wildcard_parameters_file_configures_every_node_but_own_typos_still_fail(tmp_path, ros_domain):
    shared = tmp_path / "params.yaml"
    shared.write_text(f"""/**:
  ros__parameters:
    segments: 2
    step_timeout: 1.0
    acura: 1.0
    not_anyones: 3
artforms_prim:
  ros__parameters:
    output_dir: {tmp_path / 'prim'}
""")
    # PRIM ignores TASK's segments (and the foreign not_anyones) from /**, takes acura and step_timeout
    p = _start(MODULES["artforms_prim"], "--params-file", str(shared), cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        out = ""
        while "ARTFORMS planner ready" not in out and time.monotonic() < deadline:
            line = p.stdout.readline()
            if not line:
                break
            out += line
        assert "ARTFORMS planner ready" in out, out
        assert "ignoring ['not_anyones', 'segments']" in out
    finally:
        p.send_signal(2)
        _finish(p, timeout=30)
    typo = tmp_path / "typo.yaml"
    typo.write_text(shared.read_text() + "    step_timeuot: 2.0\n")
    rc, out = _finish(_start(MODULES["artforms_prim"], "--params-file", str(typo), cwd=tmp_path))
    assert rc == 2 and "unknown parameter(s) ['step_timeuot']" in out, out


def test_every_node_parameter_is_documented(ctx, tmp_path):
    """docs/parameters.md holds the node tables as generated, and they are what the nodes declare:
    the schema nodes declare from NODE_PARAMS; the recorder's own declarations match its table."""
    from artforms_ros.ros.recorder_node import BagRecorder
    from artforms_ros.ros.ros_params import NODE_PARAMS, RECORDER_PARAMS, describe_node_parameters, node_parameters_markdown

    doc = (ROOT / "docs" / "parameters.md").read_text()
    assert "\n".join(node_parameters_markdown()) in doc, \
        "regenerate docs/parameters.md with `artforms params --markdown`"
    text = "\n".join(describe_node_parameters())
    for node, params in NODE_PARAMS.items():
        assert f"### `{node}`" in doc and f"node parameters of {node}:" in text
        for p in params:
            assert f"| `{p.name}` |" in doc and f"  {p.name}" in text
    rec = BagRecorder(str(tmp_path / "bag"), context=ctx)
    try:
        declared = set(rec._parameters) - {"use_sim_time", "start_type_description_service"}
        assert declared == {p.name for p in RECORDER_PARAMS}
    finally:
        rec.destroy_node()      # closes the bag
    # `artforms params` prints both the configuration and the node parameters
    out = subprocess.run([sys.executable, "-m", "artforms_ros.cli.main", "params"], capture_output=True, text=True,
                         env=_env(), timeout=60).stdout
    assert "step_timeout [s] = 0.25" in out and "hand_type = 'point'" in out and "acura" in out


def test_seed_parameter_re_derives_cmac_seed_unless_it_is_given(ctx, tmp_path):
    from artforms_ros.ros.hand_fk_node import HandFkNode

    pinned = tmp_path / "pinned.yaml"
    pinned.write_text("artforms:\n  cmac_seed: 11\n")
    cases = [({"seed": 7}, 7), ({"seed": 2**31 + 5}, 5), ({"seed": 7, "cmac_seed": 3}, 3), ({}, 0),
             ({"seed": 7, "config_file": str(pinned)}, 11)]
    for i, (over, want) in enumerate(cases):
        node = HandFkNode(node_name=f"fk{i}", context=ctx,
                          parameter_overrides=[Parameter(k, value=v) for k, v in over.items()])
        try:
            assert node.cfg["cmac_seed"] == want, (over, node.cfg["cmac_seed"])
            assert node.get_parameter("cmac_seed").value == want      # what `ros2 param get` shows
        finally:
            node.destroy_node()


def test_shipped_ros_parameter_file_runs_the_hierarchy(tmp_path, ros_domain):
    """config/ros_params_example.yaml (a /** section and per-node sections) as every node's
    --params-file: they start, take their own values, and TASK completes its segments."""
    import json

    example = ROOT / "config" / "ros_params_example.yaml"
    # a second file after it overrides TASK's segments (a node's own section beats -p, which is /**)
    short = tmp_path / "short.yaml"
    short.write_text("task_sim:\n  ros__parameters:\n    segments: 4\n")
    args = ["--params-file", str(example), "--params-file", str(short)]
    procs = {name: _start(mod, *args, cwd=tmp_path) for name, mod in MODULES.items()}
    try:
        rc, out = _finish(procs["task_sim"], timeout=120)
    finally:
        for name in ("artforms_prim", "servo_sim"):
            if procs[name].poll() is None:
                procs[name].send_signal(2)
        outs = {name: _finish(procs[name], timeout=30) for name in ("artforms_prim", "servo_sim")}
    assert rc == 0, out
    for name, (code, text) in outs.items():
        assert code == 0 and "Traceback" not in text, (name, text)
    run = tmp_path / "runs" / "params_example"
    doc = json.loads((run / "task.json").read_text())
    assert doc["reached"] == 4 and doc["failed"] == 0, doc
    assert (run / "memory.npz").is_file() and (run / "servo_feedforward.npz").is_file()
    prim_log = outs["artforms_prim"][1]
    assert "ignoring ['segments']" not in prim_log        # segments is in task_sim's own section
    assert "ARTFORMS planner ready" in prim_log


def test_a_parameter_files_value_for_a_node_is_its_own_sections_over_a_wildcards(tmp_path):
    """params_file_value: what a node in a namespace gets from a ROS parameter file (its section,
    by its fully qualified name, over ``/**``); None when not given;
    a file that is not a parameter file is a ConfigError naming it."""
    from artforms_ros.core.errors import ConfigError
    from artforms_ros.ros.ros_params import params_file_value

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    hand_type: point\n    joint_names: [a, b]\n"
                 "/arm/artforms_prim:\n  ros__parameters:\n    hand_type: pose_stamped\n"
                 "hand_fk:\n  ros__parameters:\n    joint_states_topic: /joint_states\n")
    assert params_file_value(f, "hand_type", "artforms_prim", "/arm") == "pose_stamped"
    assert params_file_value(f, "hand_type", "artforms_prim", "") == "point"       # not its namespace
    assert params_file_value(f, "joint_names", "artforms_prim", "/arm") == ["a", "b"]
    assert params_file_value(f, "joint_states_topic", "hand_fk", "") == "/joint_states"
    assert params_file_value(f, "joint_states_topic", "artforms_prim", "") is None
    assert params_file_value(f, "joint_states_topic", "hand_fk", "/arm") is None    # "hand_fk" is /hand_fk
    bad = tmp_path / "bad.yaml"
    bad.write_text("- just a list\n")
    with pytest.raises(ConfigError, match="bad.yaml"):
        params_file_value(bad, "hand_type", "artforms_prim")
