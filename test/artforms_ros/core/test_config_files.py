"""User file errors are one-line ConfigErrors naming the file and the problem (issue: careless users)."""

from pathlib import Path

import pytest

from artforms_ros.core.config import load_config, make_config, planner_memory_bytes, read_target_file
from artforms_ros.core.errors import ConfigError


def _one_line(e: pytest.ExceptionInfo, *words: str) -> str:
    text = str(e.value)
    assert "\n" not in text
    for w in words:
        assert w in text, text
    return text


def test_non_utf8_config_and_target_files_are_one_line_errors(tmp_path):
    cfg = tmp_path / "latin1.yaml"
    cfg.write_bytes("artforms:\n  # Gelenkwinkel in Grad \xb0\n  num_joints: 3\n".encode("latin-1"))
    with pytest.raises(ConfigError) as e:
        load_config(cfg)
    _one_line(e, str(cfg), "UTF-8", "0xb0")
    tgt = tmp_path / "targets.tgt"
    tgt.write_bytes(b"0 22\n\xff\xfe 1 2\n")
    with pytest.raises(ConfigError) as e:
        read_target_file(tgt)
    _one_line(e, str(tgt), "UTF-8")
    ok = tmp_path / "ok.yaml"
    ok.write_text(f"artforms:\n  target_file_name: {tgt.name}\n")
    with pytest.raises(ConfigError) as e:
        load_config(ok)
    _one_line(e, "target file", "UTF-8")


@pytest.mark.parametrize("text", ["", "# only a comment\n", "artforms:\n", "artforms: {}\n", "{}\n"])
def test_empty_config_file_is_refused(tmp_path, text):
    p = tmp_path / "empty.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_config(p)
    _one_line(e, str(p), "empty")


def test_unreadable_and_bad_yaml_files(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_config(tmp_path)        # a directory
    _one_line(e, str(tmp_path))
    p = tmp_path / "bad.yaml"
    p.write_text("artforms:\n  num_joints: [3\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    _one_line(e, str(p), "YAML")


def test_home_posture_outside_the_stops_is_refused_not_clamped():
    with pytest.raises(ConfigError) as e:
        make_config({"home_posture_deg": [90.0, 5.0, 90.0]})
    _one_line(e, "home_posture_deg[1] = 5.0", "[10.0, 210.0]")
    with pytest.raises(ConfigError):
        make_config({"max_joints_deg": [210.0, 210.0, 80.0]})   # the default home (90) is now outside
    assert make_config({"home_posture_deg": [10.0, 210.0, 90.0]})["home_posture_deg"] == [10.0, 210.0, 90.0]


def test_memsize_beyond_the_memory_budget_is_refused_with_the_number():
    with pytest.raises(ConfigError) as e:
        make_config({"memsize": 268435456})
    text = _one_line(e, "memsize = 268435456", "GiB")
    assert f"{planner_memory_bytes(make_config({}) | {'memsize': 268435456}) / 2**30:.2f}" in text
    assert make_config({"memsize": 1_000_000})["memsize"] == 1_000_000     # 40 MB: fine


def test_joint_mapping_parameters_are_validated():
    cfg = make_config({"joint_offsets_deg": [0.0, 180.0, 180.0], "joint_directions": [1, -1, 1]})
    assert cfg["joint_directions"] == [1.0, -1.0, 1.0]
    with pytest.raises(ConfigError, match="joint_directions"):
        make_config({"joint_directions": [1.0, 0.5, 1.0]})
    with pytest.raises(ConfigError, match="joint_offsets_deg"):
        make_config({"joint_offsets_deg": [0.0, 180.0]})
    assert make_config({"num_joints": 5})["joint_offsets_deg"] == [0.0] * 5


def test_a_relative_target_file_is_found_beside_the_file_then_among_the_shipped_ones(tmp_path):
    from artforms_ros.core.config import load_config

    cfg_file = tmp_path / "arm.yaml"
    cfg_file.write_text("artforms:\n  target_file_name: targets_8.tgt\n")
    cfg = load_config(cfg_file)
    assert len(cfg["targets"]) == 8 and Path(cfg["target_file_name"]).parent.name == "config"   # the shipped one
    (tmp_path / "targets_8.tgt").write_text("1 20\n2 21\n")
    cfg = load_config(cfg_file)
    assert cfg["targets"] == [[1.0, 20.0], [2.0, 21.0]]                                           # beside wins
    cfg_file.write_text("artforms:\n  target_file_name: nowhere.tgt\n")
    with pytest.raises(ConfigError, match="beside the configuration file, then among the shipped"):
        load_config(cfg_file)


def test_num_joints_follows_from_the_links_when_not_given(tmp_path):
    from artforms_ros.core.config import load_config

    f = tmp_path / "five.yaml"
    f.write_text("artforms:\n  linkages: [8, 7, 6, 5, 4]\n  targets: [[10, 10]]\n")
    cfg = load_config(f)
    assert cfg.n == 5 and len(cfg["home_posture_deg"]) == 5
    f.write_text("artforms:\n  num_joints: 3\n  linkages: [8, 7, 6, 5, 4]\n  targets: [[10, 10]]\n")
    with pytest.raises(ConfigError, match="has 5 entries but num_joints = 3"):
        load_config(f)                                          # a count given and contradicted is still an error


def test_a_file_without_targets_runs_no_task_but_says_how_to_give_them(tmp_path):
    from artforms_ros.core.config import load_config
    from artforms_ros.run.run_policy import check_run_config
    from artforms_ros.studies.experiment import run_experiment

    f = tmp_path / "no_targets.yaml"
    f.write_text("artforms:\n  linkages: [10, 12, 15]\n")
    cfg = load_config(f)                                        # PRIM takes its targets from the topic: loads
    for run in (lambda: run_experiment(cfg, segments=2, progress=False), lambda: check_run_config(cfg)):
        with pytest.raises(ConfigError, match="gives no targets: add 'targets:.*artforms config --targets K"):
            run()
    assert run_experiment(load_config(f, {"targets": [[5.0, 25.0]]}), segments=2, progress=False).rows
