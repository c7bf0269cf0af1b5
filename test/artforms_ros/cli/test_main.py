"""cli.main: `artforms experiment` writes every output, configuration errors are reported clearly."""

import json

from artforms_ros.cli.main import main


def test_cli_experiment_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["experiment", "--config", "seed_3joint_chained.yaml", "--segments", "24", "--out", str(out),
                 "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for k in ("segments", "completed_segments", "memory_vectors", "memory_fraction", "heuristic_steps_last_100",
              "postural_error_last_100", "hand_effort_last_100", "slew_rate_last_100", "steps_per_second",
              "wall_time_s"):
        assert k in summary
    assert summary["segments"] == 24
    for f in ("metrics.csv", "metrics.png", "postures.png", "memory.npz"):
        assert (out / f).stat().st_size > 0
    assert len((out / "metrics.csv").read_text().splitlines()) == 25


def test_cli_reports_config_errors_clearly(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("artforms:\n  num_joints: 3\n  memsize: -1\n")
    assert main(["experiment", "--config", str(bad), "--segments", "2", "--out", str(tmp_path / "o")]) == 2
    assert "memsize" in capsys.readouterr().err
