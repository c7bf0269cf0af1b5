import json

import numpy as np
import pytest

from artforms_ros.studies.baseline import DLSController, run_dls_experiment
from artforms_ros.cli.main import main
from artforms_ros.core.config import load_config


def test_dls_step_moves_the_hand_along_the_requested_direction():
    links = np.array([10.0, 12.0, 15.0])
    ctl = DLSController(links, np.radians([-720] * 3), np.radians([720] * 3), mu=0.01)
    from artforms_ros.core.arm import PlanarArm

    arm = PlanarArm(links, np.radians([-720] * 3), np.radians([720] * 3))
    th = np.radians([60.0, 130.0, 120.0])
    d = np.array([0.6, 0.8])
    dth = ctl.step_once(th, 0.1 * d)
    moved = arm.hand(th + dth) - arm.hand(th)
    np.testing.assert_allclose(moved, 0.1 * d, atol=2e-3)


def test_dls_experiment_completes_with_straight_paths(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml")
    rows = run_dls_experiment(cfg, 16)
    assert all(r.completed for r in rows)
    assert np.mean([r.hand_effort for r in rows]) < 0.1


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


def test_cli_compare_prints_both_columns(capsys):
    assert main(["compare", "--segments", "16", "--window", "8"]) == 0
    out = capsys.readouterr().out
    assert "ARTFORMS" in out and "DLS" in out and "hand_effort" in out


def test_bench_quick_reports_every_figure(capsys):
    assert main(["bench", "--quick", "--json", "--no-dds"]) == 0
    res = json.loads(capsys.readouterr().out)
    for k in ("cmac_rectangular_compiled_lookup_us", "cmac_rectangular_compiled_in_loop_lookup_learn_us",
              "cmac_tapered_numpy_lookup_learn_us", "planner_3joint_trained_steps_per_second",
              "planner_9joint_trained_steps_per_second", "dls_step_3joint_us", "servo_9joint_1khz_realtime_factor"):
        assert res[k] > 0, k


def test_dls_step_at_a_stop_moves_the_hand_with_the_free_joints():
    """A joint held at its stop is taken out of the step (active set) instead of being clipped
    afterwards, so the hand still goes the requested way."""
    from artforms_ros.core.arm import PlanarArm

    links = np.array([10.0, 12.0, 15.0])
    lo, hi = np.radians([60.0, 10.0, 10.0]), np.radians([300.0, 210.0, 210.0])
    arm = PlanarArm(links, lo, hi)
    th0 = np.radians([60.0, 130.0, 120.0])            # base at its lower stop
    d = np.array([0.5, 0.0])
    free = DLSController(links, lo, hi, mu=0.01)
    plain = DLSController(links, np.radians([-720] * 3), np.radians([720] * 3), mu=0.01)
    assert plain.step_once(th0, d)[0] < 0          # the unconstrained step would turn the base past its stop
    th = th0.copy()
    free.segment(th, arm.hand(th0) + 2 * d / np.hypot(*d), max_steps=1)
    assert th[0] == pytest.approx(lo[0])
    moved = arm.hand(th) - arm.hand(th0)
    unit = d / np.hypot(*d)
    clipped = arm.hand(arm.clamp(th0 + plain.step_once(th0, unit))) - arm.hand(th0)
    err_free, err_clipped = np.hypot(*(moved - unit)), np.hypot(*(clipped - unit))
    assert err_free < 0.1 and err_free < 0.5 * err_clipped     # one unit step along d, unlike the clipped step


def test_dls_joint_limit_term_moves_joints_off_their_stops_in_the_null_space():
    from artforms_ros.core.arm import PlanarArm

    n = 5
    links = np.full(n, 4.0)
    lo, hi = np.radians([10.0] * n), np.radians([210.0] * n)
    arm = PlanarArm(links, lo, hi)
    th0 = np.radians([90.0, 200.0, 150.0, 150.0, 150.0])
    target = arm.hand(th0) + np.array([0.0, 1.5])
    out = {}
    for lg in (0.0, 0.05):
        th = th0.copy()
        DLSController(links, lo, hi, mu=0.1, limit_gain=lg, acura=0.5).segment(th, target, max_steps=1)
        out[lg] = th
    # the same hand step, but joint 2 (near its 210 deg stop) backs off with the limit term
    np.testing.assert_allclose(arm.hand(out[0.05]), arm.hand(out[0.0]), atol=0.02)
    assert out[0.05][1] < out[0.0][1] - np.radians(0.5)


def test_dls_ratchet_engages_like_the_planners():
    links = np.full(4, 4.0)
    ctl = DLSController(links, np.radians([10.0] * 4), np.radians([210.0] * 4), ratchet=True)
    th = np.radians([90.0, 150.0, 150.0, 150.0])
    from artforms_ros.core.arm import fk
    ctl.segment(th, np.array(fk(th, links)) + 3.0, max_steps=2)
    assert ctl.engaged[0] and np.degrees(ctl.lo[1]) == pytest.approx(90) and np.degrees(ctl.hi[1]) == pytest.approx(180)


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
