"""Stop-aware reachability (PlanarArm.reachable), its use by the sequencer and the experiment,
and the clear errors for unusable target sets and segment counts."""

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.cli.main import main
from artforms_ros.core.config import load_config
from artforms_ros.core.errors import ConfigError, TargetError
from artforms_ros.studies.experiment import run_experiment
from artforms_ros.core.sequencer import Sequencer

D = np.radians


def random_arm(rng, n):
    links = rng.uniform(1.0, 3.0, n)
    lo = D(rng.uniform(10, 120, n))
    return PlanarArm(links, lo, lo + D(rng.uniform(40, 180, n)))


@pytest.mark.parametrize("n", [2, 3, 5, 9, 20])
def test_every_hand_position_of_a_posture_inside_the_stops_is_reachable(n):
    rng = np.random.default_rng(n)
    for _ in range(3):
        a = random_arm(rng, n)
        lo, hi = a.reach_limits()
        hands = np.array([a.hand(t) for t in lo + rng.uniform(size=(200, n)) * (hi - lo)])
        assert a.reachable_many(hands).all()


@pytest.mark.parametrize("n", [20, 50])
def test_near_full_reach_of_a_long_chain_is_reachable(n):
    # hands at 70-100 % of the reach of long chains with the ratchet's [90, 180] deg box: the
    # box-sampled starts are tight curls there, the aimed arc start is not (a 50-joint arm had 3
    # of its 8 octagon targets wrongly refused)
    rng = np.random.default_rng(n)
    a = PlanarArm(np.full(n, 0.74), D(np.full(n, 10.0)), D(np.full(n, 210.0)), ratchet=True)
    th = np.column_stack([D(rng.uniform(10, 210, 60)), D(rng.uniform(180 - 240 / n, 180, (60, n - 1)))])
    hands = np.array([a.hand(t) for t in th])
    assert np.hypot(*hands.T).min() > 0.7 * a.reach
    assert a.reachable_many(hands).all()


def test_a_yes_comes_with_a_posture_inside_the_stops_that_puts_the_hand_there():
    rng = np.random.default_rng(7)
    a = random_arm(rng, 4)
    pts = rng.uniform(-a.reach, a.reach, (200, 2))
    ok = a.reachable_many(pts)
    assert 0 < ok.sum() < len(pts)
    for p in pts[ok][:30]:
        theta, dist = a.solve(p)
        assert np.all(theta >= a.min_joints - 1e-12) and np.all(theta <= a.max_joints + 1e-12)
        assert np.hypot(*(a.hand(theta) - p)) == pytest.approx(dist) and dist <= a.reach_tolerance


def test_a_no_agrees_with_a_dense_grid_of_postures():
    """3 joints: every point declared unreachable is farther than the tolerance from the hand
    positions of a 100^3 grid over the stop box (the grid can only overestimate the distance)."""
    rng = np.random.default_rng(3)
    a = random_arm(rng, 3)
    g = np.stack(np.meshgrid(*[np.linspace(a.min_joints[i], a.max_joints[i], 100) for i in range(3)],
                             indexing="ij"), -1).reshape(-1, 3)
    phi = np.cumsum(g, 1)
    s = np.array([1.0, -1.0, 1.0])
    H = np.stack([(s * a.links * np.cos(phi)).sum(1), (s * a.links * np.sin(phi)).sum(1)], 1)
    pts = rng.uniform(-a.reach, a.reach, (150, 2))
    ours = a.reach_distances(pts)
    grid = np.array([np.min(np.hypot(*(H - p).T)) for p in pts])
    assert np.all(ours <= grid + 1e-9)      # the search never does worse than the grid
    no = ~a.reachable_many(pts)
    assert no.sum() > 10 and np.all(grid[no] > a.reach_tolerance)


def test_stops_make_annulus_points_unreachable():
    # 2 links of 1: elbow limited to [150, 210] deg keeps the hand between 1.93 and 2 lu from the base
    a = PlanarArm(np.ones(2), D([-720, 150]), D([720, 210]))
    assert a.in_annulus(np.array([[0.5, 0.0]]))[0] and not a.reachable((0.5, 0.0))
    assert a.reachable((1.95, 0.2)) and a.reachable((0.0, 2.0)) and not a.reachable((0.0, 2.01))


def test_ratchet_arm_is_judged_within_the_ratchet_stops():
    a = PlanarArm(np.ones(3), D([10, 10, 10]), D([210, 210, 210]), ratchet=True)
    lo, hi = a.reach_limits()
    np.testing.assert_allclose(np.degrees(lo), [10, 90, 90])
    np.testing.assert_allclose(np.degrees(hi), [210, 180, 180])
    folded = a.hand(D([90, 30, 30]))       # reachable only with joints below 90 deg
    assert not a.reachable(folded)
    assert PlanarArm(np.ones(3), D([10] * 3), D([210] * 3)).reachable(folded)


def test_sequencer_skips_a_stop_blocked_target_and_errors_when_none_is_left():
    a = PlanarArm(np.ones(2), D([-720, 150]), D([720, 210]))
    seq = Sequencer([(0.5, 0.0), (1.95, 0.2)], segments=4, reachable=a.reachable)
    assert [s.target_index for s in seq.skipped] == [0] and "joint stops" in seq.skipped[0].reason
    assert {p.target_index for p in seq} == {1}
    with pytest.raises(TargetError, match="none of the 1 targets is usable"):
        Sequencer([(0.5, 0.0)], segments=4, reachable=a.reachable)
    with pytest.raises(ConfigError, match="segments must be >= 1"):
        Sequencer([(1.95, 0.2)], segments=0)


def test_experiment_refuses_zero_segments_and_unreachable_target_sets(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", {"targets": [[0.0, 40.0]], "target_file_name": ""})
    with pytest.raises(TargetError, match="none of the 1 targets"):
        run_experiment(cfg, segments=3, progress=False)
    with pytest.raises(ConfigError, match=">= 1"):
        run_experiment(load_config(config_dir / "seed_3joint_chained.yaml"), segments=0, progress=False)


def test_cli_experiment_one_line_errors(tmp_path, capsys):
    cfg = tmp_path / "far.yaml"
    cfg.write_text("artforms:\n  targets: [[0.0, 40.0], [50.0, 0.0]]\n")
    assert main(["experiment", "--config", str(cfg), "--segments", "3", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error: none of the 2 targets is usable" in err and "Traceback" not in err
    with pytest.raises(SystemExit):
        main(["experiment", "--segments", "0", "--out", str(tmp_path / "o")])
    assert "must be >= 1" in capsys.readouterr().err
