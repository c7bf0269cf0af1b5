"""User file errors are one-line ConfigErrors naming the file and the problem (issue: careless users)."""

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
