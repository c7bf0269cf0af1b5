import math

import pytest
import yaml

from artforms_ros.core.config import SCHEMA, SCHEMA_BY_NAME, describe_parameters, load_config, make_config
from artforms_ros.core.errors import ConfigError


def test_shipped_configs_load(config_dir):
    for p in sorted(config_dir.glob("*.yaml")):
        if p.name.startswith("ros_params_"):   # ROS parameter files for the nodes (test_ros_params.py, test_real_arm.py)
            continue
        cfg = load_config(p)
        assert len(cfg["linkages"]) == cfg.n
        assert len(cfg["targets"]) >= 1


def test_unknown_key_is_named(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump({"artforms": {"num_joints": 3, "lamda": 0.5}}))
    with pytest.raises(ConfigError, match="lamda"):
        load_config(f)


def test_wrong_length_array_names_parameter_and_num_joints():
    with pytest.raises(ConfigError, match=r"linkages.*num_joints = 4"):
        make_config({"num_joints": 4, "linkages": [1, 2, 3]})
    with pytest.raises(ConfigError, match="kv"):
        make_config({"kv": [1, 1, 1]})


@pytest.mark.parametrize("key,value,pattern", [
    ("general", 0, "out of range"), ("eta", 1.5, "out of range"), ("memsize", -3, "out of range"),
    ("phi_90_deg", 200.0, "out of range"), ("heuristic_mode", 7, "not one of"), ("tapered", "round", "not one of"),
    ("lambda", float("nan"), "finite"), ("ratchet", "yes", "true or false"), ("num_joints", 2.5, "integer"),
    ("targets", [[1.0]], r"\[x, y\]"), ("min_joints_deg", [10, 10, 300], "below max_joints_deg"),
])
def test_out_of_range_or_mistyped_values(key, value, pattern):
    with pytest.raises(ConfigError, match=pattern):
        make_config({key: value})


def test_ros_parameter_file_form_and_target_file(tmp_path):
    (tmp_path / "t.tgt").write_text("# x y\n1 20\n-2, 21\n")
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({"artforms_prim": {"ros__parameters": {"memsize": 1000, "target_file_name": "t.tgt"}}}))
    cfg = load_config(f)
    assert cfg["memsize"] == 1000 and cfg["targets"] == [[1.0, 20.0], [-2.0, 21.0]]
    (tmp_path / "bad.tgt").write_text("1 nan\n")
    with pytest.raises(ConfigError, match="finite"):
        make_config({"target_file_name": str(tmp_path / "bad.tgt")})


def test_n_joint_defaults_scale_and_schema_is_documented():
    cfg = make_config({"num_joints": 6})
    assert len(cfg["kv"]) == 5 and len(cfg["home_posture_deg"]) == 6
    text = "\n".join(describe_parameters())
    for p in SCHEMA:
        assert p.name in text and p.description
    assert math.isclose(make_config({})["eta"], 0.5)


def test_docs_parameters_md_is_current(config_dir):
    from artforms_ros.core.config import parameters_markdown

    doc = (config_dir.parent / "docs" / "parameters.md").read_text()
    assert "\n".join(parameters_markdown()) in doc, "regenerate docs/parameters.md with `artforms params --markdown`"


def test_seed_rules_are_valid_keys_that_differ_from_the_defaults_or_the_rule_and_are_the_documented_ones(config_dir):
    from artforms_ros.core.config import SEED_RULES

    cfg = load_config(config_dir / "seed_3joint_chained.yaml", SEED_RULES)
    assert all(cfg[k] == v for k, v in SEED_RULES.items())
    from artforms_ros.core.arm_config import derived_config

    rule = derived_config(3)
    # each differs from the default, or undoes what the configuration rule sets
    assert all(SCHEMA_BY_NAME[k].default != v or (k in rule and rule[k] != v) for k, v in SEED_RULES.items())
    doc = (config_dir.parent / "docs" / "learning.md").read_text()
    block = doc.split("## Running the seed's rules exactly", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    assert yaml.safe_load(block) == SEED_RULES


def test_exponent_floats_that_yaml_1_1_reads_as_strings_are_numbers(config_dir):
    # PyYAML needs 1.0e+9; users write 1e9 and 1.0e9, which it returns as strings
    for text in ("agc_trust_count: 1e9", "agc_trust_count: 1.0e9", "agc_trust_count: 1.0e+9"):
        assert load_config(config_dir / "seed_3joint_chained.yaml", yaml.safe_load(text))["agc_trust_count"] == 1e9
    with pytest.raises(ConfigError, match="must be a number"):
        load_config(config_dir / "seed_3joint_chained.yaml", {"agc_trust_count": "1e9 please"})
