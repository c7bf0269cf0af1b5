
import numpy as np

from artforms_ros.studies.baseline import run_dls_experiment
from artforms_ros.cli.main import main
from artforms_ros.core.config import load_config


def test_dls_experiment_completes_with_straight_paths(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml")
    rows = run_dls_experiment(cfg, 16)
    assert all(r.completed for r in rows)
    assert np.mean([r.hand_effort for r in rows]) < 0.1


def test_cli_compare_prints_both_columns(capsys):
    assert main(["compare", "--segments", "16", "--window", "8"]) == 0
    out = capsys.readouterr().out
    assert "ARTFORMS" in out and "DLS" in out and "hand_effort" in out


def test_comparison_start_postures(config_dir):
    from artforms_ros.studies.baseline import start_posture_deg

    cfg = load_config(config_dir / "seed_9joint_uncurl.yaml")
    assert start_posture_deg(cfg, "folded") == [90.0] + [30.0, 200.0] * 4
    assert start_posture_deg(cfg, "curvate") == [90.0] + [150.0] * 8
    assert start_posture_deg(cfg, "config") == cfg["home_posture_deg"]


def test_cli_compare_starts_and_gains(capsys):
    assert main(["compare", "--segments", "8", "--window", "4", "--start", "curvate", "folded", "--null-gain", "0.1",
                 "--limit-gain", "0.05", "--ratchet", "off"]) == 0
    out = capsys.readouterr().out
    assert "curvate start" in out and "folded start" in out and "null-space gain 0.1" in out
    assert out.count("reached, fraction of all 8 segments") == 2
