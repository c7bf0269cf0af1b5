"""studies.robustness: the generated suites (curvate and user families), their runs, resumption and
reports, `artforms robustness` / `stability` / `config` (the criteria themselves: test_criteria.py)."""

import csv
import io
import json

import numpy as np
import pytest

from artforms_ros.cli.main import main
from artforms_ros.core.config import make_config
from artforms_ros.core.constraints import line_floor
from artforms_ros.studies.criteria import postural_bound
from artforms_ros.core.planner import ArtformsPlanner
from artforms_ros.studies.robustness import FLOOR_FRACTION, LINK_RATIO, REACH, cell_config, derived_config, generate_suite, run_suite


def test_generated_suite_is_deterministic_untuned_and_reachable():
    a, b, c = generate_suite(5, (3, 7), 2), generate_suite(5, (3, 7), 2), generate_suite(6, (3, 7), 2)
    assert a == b and a != c
    for g in a:
        links = np.array(g.links)
        assert links.sum() == pytest.approx(REACH, abs=1e-2) and links.max() / links.min() <= LINK_RATIO + 1e-3
        cfg = make_config(cell_config(g, "wander40", 1, 100))
        arm = ArtformsPlanner(cfg).arm
        lo, hi = arm.reach_limits()
        home = np.radians(g.home_deg)
        assert np.all(home >= lo - 1e-9) and np.all(home <= hi + 1e-9)
        for task, k in (("chained8", 8), ("wander40", 40)):
            t = np.array(g.targets[task])
            assert len(t) == k and arm.reachable_many(t).all()
            assert np.all(np.hypot(*np.diff(t, axis=0).T) >= 0.2 * REACH - 1e-3)
        # along every chained line, from home and round the loop, the constraint can be held
        theta, a = home, arm.hand(home)
        for b in [np.array(p) for p in g.targets["chained8"]] + [np.array(g.targets["chained8"][0])]:
            floor, theta = line_floor(arm, theta, a, b, np.ones(g.n - 1))
            assert floor <= FLOOR_FRACTION * postural_bound(g.n)
            a = b
        # the configuration depends on n only (the general rule), not on the arm
        rule = make_config(derived_config(g.n))
        assert all(cfg[k] == rule[k] for k in derived_config(g.n))


def test_run_suite_writes_outputs_and_resumes(tmp_path):
    log = io.StringIO()
    s = run_suite(tmp_path, seed=1, segments=40, joints=(3,), arms_per_n=1, seeds_per_arm=1, workers=1, stream=log)
    assert s["runs"] == 2 and "2 to run" in log.getvalue()
    with open(tmp_path / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["task"] for r in table] == ["chained8", "wander40"] and all(r["segments"] == "40" for r in table)
    assert table[0]["converged"] == "False" and "only 40 segments" in table[0]["reason"]
    assert (tmp_path / "fraction_vs_n.png").stat().st_size > 1000 and "| 3 | 2 |" in (tmp_path / "report.md").read_text()
    cell = tmp_path / "cells" / table[0]["cell"]
    assert json.loads((cell / "result.json").read_text())["cell"] == table[0]["cell"]
    assert len((cell / "metrics.csv").read_text().splitlines()) == 41
    log2 = io.StringIO()
    run_suite(tmp_path, seed=1, segments=40, joints=(3,), arms_per_n=1, seeds_per_arm=1, workers=1, stream=log2)
    assert "2 already done" in log2.getvalue() and "0 to run" in log2.getvalue()
    # a cell whose stored configuration is not the one the suite now generates is run again
    stored = json.loads((cell / "config.json").read_text())
    stored["artforms"]["linkages"][0] += 0.5
    (cell / "config.json").write_text(json.dumps(stored))
    log3 = io.StringIO()
    run_suite(tmp_path, seed=1, segments=40, joints=(3,), arms_per_n=1, seeds_per_arm=1, workers=1, stream=log3)
    assert "1 already done" in log3.getvalue() and "1 to run" in log3.getvalue()


def test_robustness_cells_run_on_a_scheduler_and_workers_started_separately(tmp_path, capsys):
    """`artforms robustness --scheduler ADDRESS`: the cells go to a Dask scheduler started apart
    (`dask scheduler` + `dask worker`), the results are the same files as on the embedded cluster,
    and a rerun there finds them done."""
    from dask_testing import dask_scheduler

    from artforms_ros.cli.main import main

    out = tmp_path / "out"
    args = ["robustness", "--out", str(out), "--seed", "1", "--segments", "40", "--joints", "3", "--arms-per-n", "1",
            "--seeds-per-arm", "1"]
    with dask_scheduler(tmp_path, workers=2) as address:
        assert main([*args, "--scheduler", address]) == 0
        with open(out / "results.csv") as f:
            table = list(csv.DictReader(f))
        assert [r["task"] for r in table] == ["chained8", "wander40"] and all(r["segments"] == "40" for r in table)
        assert all(len((out / "cells" / r["cell"] / "metrics.csv").read_text().splitlines()) == 41 for r in table)
    log = io.StringIO()
    run_suite(out, seed=1, segments=40, joints=(3,), arms_per_n=1, seeds_per_arm=1, workers=1, stream=log)
    assert "2 already done" in log.getvalue() and "0 to run" in log.getvalue()


def test_cli_stability_reads_a_run(tmp_path, capsys):
    assert main(["experiment", "--segments", "30", "--out", str(tmp_path), "--quiet", "--window", "10"]) == 0
    assert (tmp_path / "stability.md").read_text().count("\n| 0-9 |") == 1
    capsys.readouterr()
    assert main(["stability", str(tmp_path / "metrics.csv"), "--window", "15", "--joints", "3"]) == 0
    out = capsys.readouterr().out
    assert "| 15-29 |" in out and "converged: False" in out
    assert main(["stability", str(tmp_path / "nope")]) == 2


def test_the_generator_refuses_a_line_along_which_the_stops_forbid_the_posture():
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.studies.robustness import _line_ok

    wide = PlanarArm(np.ones(4), np.radians([-360] + [5] * 3), np.radians([360] + [355] * 3))
    stopped = PlanarArm(np.ones(4), np.radians([-360] + [5] * 3), np.radians([100] + [355] * 3))
    t0, t1 = np.radians([90, 120, 120, 120]), np.radians([130, 120, 120, 120])   # base to 130 deg
    a, b = wide.hand(t0), wide.hand(t1)
    end = _line_ok(wide, t0, a, b)
    assert end is not None and np.allclose(wide.hand(end), b, atol=1e-3)
    assert _line_ok(stopped, t0, a, b) is None


def test_the_user_family_draws_every_line_reachable_and_its_floors():
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.core.constraints import line_points
    from artforms_ros.studies.robustness import USER_TASK, generate_user_suite

    arms = generate_user_suite(3, joints=(3, 5, 10), arms_per_n=2)
    assert len({a.arm_id for a in arms}) == 6
    for a in arms:
        arm = PlanarArm(np.array(a.links), np.radians(a.min_deg), np.radians(a.max_deg),
                        ratchet=derived_config(a.n)["ratchet"])
        assert np.all(np.radians(a.home_deg) >= arm.min_joints - 1e-9)
        assert np.all(np.radians(a.home_deg) <= arm.max_joints + 1e-9)
        t = [np.array(p) for p in a.targets[USER_TASK]]
        assert len(t) == 6 and len(a.floors[USER_TASK]) == 6
        for i in range(6):
            assert arm.reachable_many(line_points(t[i - 1], t[i])).all()
        assert all(np.isfinite(a.floors[USER_TASK]))
        assert 20.0 <= sum(a.links) <= 50.0


def test_run_suite_user_family_reports_both_judgements(tmp_path):
    log = io.StringIO()
    s = run_suite(tmp_path, seed=2, segments=40, joints=(3,), arms_per_n=1, seeds_per_arm=1, workers=1,
                  family="user", overrides={"postural_projection": "nullspace"}, stream=log)
    assert s["family"] == "user" and s["runs"] == 1 and "comparator_completes" in s
    row = next(csv.DictReader(open(tmp_path / "results.csv")))
    assert row["floors"] and row["dls_completed"] != "" and row["stable_fixed_bound"] in ("True", "False")
    # the floors judged (and reported) in the units of the run's postural error: at its hand step
    from artforms_ros.studies.robustness import USER_TASK, generate_user_suite

    arm = generate_user_suite(2, (3,), 1)[0]
    step = json.loads(next((tmp_path / "cells").iterdir()).joinpath("config.json").read_text())["artforms"]["step_length"]
    assert step != 1.0
    np.testing.assert_allclose([float(x) for x in row["floors"].split()],
                               np.asarray(arm.floors[USER_TASK]) / np.sqrt(step), rtol=1e-3, atol=1e-3)
    assert row["stable_vs_comparator"] in ("True", "False") and len(row["dls_postural_by_target"].split()) == 6
    assert "fraction_stable_vs_comparator" in s and "against the larger of the floor" in (tmp_path / "report.md").read_text()
    cfg = json.loads(next((tmp_path / "cells").iterdir()).joinpath("config.json").read_text())
    assert cfg["artforms"]["postural_projection"] == "nullspace"
    assert "user family" in (tmp_path / "report.md").read_text()


def test_robustness_set_refuses_a_malformed_or_unknown_key_before_any_run(tmp_path, capsys):
    args = ["robustness", "--family", "user", "--out", str(tmp_path), "--segments", "10", "--joints", "3",
            "--arms-per-n", "1", "--seeds-per-arm", "1"]
    assert main(args + ["--set", "noequals"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    assert main(args + ["--set", "nosuchkey=1"]) == 2
    assert "nosuchkey" in capsys.readouterr().err
    assert not (tmp_path / "cells").exists()
