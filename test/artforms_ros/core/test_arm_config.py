"""core.arm_config: the general rule for an n-joint arm (null_ratio, derived_config, the home),
a user's arm as configuration values, targets drawn as a user sets them, and `artforms config`."""

import math

import numpy as np
import pytest

from artforms_ros.cli.main import main
from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.arm_config import (LINE_SPACING, MIN_HOP, PRIMARY_TASK_KEYS, TARGET_RADIUS, arm_configuration,
                                          derived_config, draw_targets, null_ratio, rule_home_deg)
from artforms_ros.core.config import make_config
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.planner import ltm_gain_bound


def test_null_ratio_is_the_ltm_gain_bound_capped_at_two():
    assert [null_ratio(n) for n in (3, 5, 7)] == [2.0, 2.0, 2.0]
    assert null_ratio(9) == pytest.approx(1.75) and null_ratio(13) == pytest.approx(1.5) == null_ratio(50)
    for n in range(2, 40):
        assert null_ratio(n) == pytest.approx(min(2.0, ltm_gain_bound(n)), abs=1e-4)


@pytest.mark.parametrize("n", [3, 4, 6, 9, 14])
def test_the_rule_is_a_valid_configuration_that_scales_with_the_reach(n):
    v = derived_config(n, 36.0)
    cfg = make_config({**v, "linkages": [36.0 / n] * n})
    assert cfg["general"] == (64 if n <= 4 else 128) and cfg["memsize"] == max(20000, 5000 * n)
    assert set(PRIMARY_TASK_KEYS) <= set(v) and v["postural_null_ratio"] == null_ratio(n)
    assert v["step_length"] == pytest.approx(1.0) and v["acura"] == pytest.approx(1.0)   # a 36th of the reach
    w = derived_config(n, 72.0)
    assert w["step_length"] == pytest.approx(2.0) and w["line_guard"] == pytest.approx(2 * v["line_guard"])


def test_the_rule_home_is_curvate_and_inside_the_stops():
    assert rule_home_deg(3, [10] * 3, [210] * 3) == [90.0, 150.0, 150.0]
    assert rule_home_deg(9, [10] * 9, [210] * 9)[1] == pytest.approx(165.0)
    assert rule_home_deg(4, [100, 10, 10, 10], [210, 140, 210, 210]) == [100.0, 140.0, 150.0, 150.0]


def test_an_arm_given_by_a_user_becomes_values_the_schema_takes_or_a_named_error():
    v = arm_configuration([4, 1.2, 6], [-10, 30, 40], [200, 220, 230])
    cfg = make_config(v)
    assert cfg.n == 3 and cfg["linkages"] == [4.0, 1.2, 6.0] and cfg["min_joints_deg"] == [-10.0, 30.0, 40.0]
    assert all(lo <= h <= hi for lo, h, hi in zip(cfg["min_joints_deg"], cfg["home_posture_deg"], cfg["max_joints_deg"]))
    for bad, said in (([4.0], "at least 2"), ([4.0, -1.0], "link"), ([4.0, math.nan], "link")):
        with pytest.raises(ConfigError, match=said):
            arm_configuration(bad)
    with pytest.raises(ConfigError, match="outside the stops"):
        arm_configuration([4, 1.2], home_deg=[300, 100])
    with pytest.raises(ConfigError):
        arm_configuration([4, 1.2, 6], [10, 10], [200, 200, 200])       # a stop per joint


def test_targets_are_drawn_as_a_user_sets_them_every_line_reachable():
    links = np.array([6.0, 5.0, 4.0, 3.0])
    arm = PlanarArm(links, np.radians([-20, 30, 40, 30]), np.radians([200, 230, 240, 250]))
    home = np.radians([90.0, 150.0, 150.0, 150.0])
    rng = np.random.default_rng(5)
    pts = draw_targets(arm, home, 6, rng)
    assert pts is not None and len(pts) == 6
    r = [float(np.hypot(*p)) for p in pts]
    assert all(TARGET_RADIUS[0] * arm.reach - 1e-9 <= x <= TARGET_RADIUS[1] * arm.reach + 1e-9 for x in r)
    chain = [arm.hand(home), *pts, pts[0]]
    for a, b in zip(chain[:-1], chain[1:]):
        if b is not chain[1]:
            assert np.hypot(*(b - a)) >= MIN_HOP * arm.reach - 1e-9 or b is pts[0]
        k = max(2, int(np.ceil(np.hypot(*(b - a)) / LINE_SPACING)) + 1)
        line = np.linspace(a, b, k)
        assert all(arm.reachable(p) for p in line)
    again = draw_targets(arm, home, 6, np.random.default_rng(5))
    assert all(np.array_equal(p, q) for p, q in zip(pts, again))

def test_artforms_config_writes_a_file_experiment_takes_unchanged(tmp_path, capsys):
    from artforms_ros.core.config import load_config
    from artforms_ros.studies.experiment import run_experiment

    out = tmp_path / "arm.yaml"
    assert main(["config", "--links", "4", "1.2", "6", "5", "--min-deg", "-10", "30", "40", "35",
                 "--max-deg", "200", "220", "230", "240", "--targets", "5", "--joint-names", "a", "b", "c", "d",
                 "--out", str(out)]) == 0
    cfg = load_config(out)
    assert cfg.n == 4 and cfg["linkages"] == [4.0, 1.2, 6.0, 5.0] and len(cfg["targets"]) == 5
    assert cfg["general"] == derived_config(4)["general"] and "# receptive field shape" in out.read_text()
    assert "joint_names" in (tmp_path / "arm_ros_params.yaml").read_text()
    res = run_experiment(cfg, segments=5, plots=False, progress=False)
    assert len(res.rows) == 5
    assert main(["config", "--links", "4", "1.2", "--out", str(out)]) == 2          # exists, no --force
    assert main(["config", "--links", "4", "1.2", "--home-deg", "300", "100", "--out", str(tmp_path / "b.yaml")]) == 2
    assert "outside the stops" in capsys.readouterr().err
    assert main(["config", "--links", "4", "1.2", "3", "--joint-names", "a", "a", "b",
                 "--out", str(tmp_path / "c.yaml")]) == 2
