"""`artforms lines` (studies/lines.py): what the stops allow along each line of a task, from
the configuration alone: which lines the task has, reachability, whether one route follows a
line, the floors; the files it writes and the table it prints."""

from __future__ import annotations

import json
import math

import numpy as np

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import load_config, make_config
from artforms_ros.core.paths import config_file
from artforms_ros.studies.lines import line_reports, report_table, task_lines, write_line_reports

# the 4-joint arm of the user family (seed 7, u04_a4) and its six chained targets
U04 = dict(num_joints=4, linkages=[4.6415, 8.0304, 7.5927, 7.1188], min_joints_deg=[-11.856, 22.904, 76.5, 61.143],
           max_joints_deg=[204.934, 233.995, 265.75, 268.854], home_posture_deg=[65.646, 106.714, 262.662, 71.833],
           targets=[[7.4889, -16.7087], [-9.2767, 8.4042], [-8.0369, -13.8531], [-3.4033, 17.7814],
                    [24.0715, 1.0141], [13.4764, -4.1456]], step_length=0.7607, acura=0.7607, kv=[1.0, 1.0, 1.0],
           ratchet=False)


def test_a_chained_task_has_the_line_from_home_and_the_cycle_and_a_reaching_task_a_line_from_home_to_each():
    cfg = make_config(U04)
    arm = PlanarArm.from_config(cfg)
    lines = task_lines(cfg, arm)
    assert [l[0] for l in lines] == ["home -> 0", "0 -> 1", "1 -> 2", "2 -> 3", "3 -> 4", "4 -> 5", "5 -> 0"]
    np.testing.assert_allclose(lines[0][1], arm.hand(np.radians(U04["home_posture_deg"])))
    np.testing.assert_allclose(lines[-1][1], U04["targets"][5])
    reach = task_lines(make_config({**U04, "restart_mode": 0}), arm)
    assert [l[0] for l in reach] == [f"home -> {i}" for i in range(6)]
    assert all(np.allclose(l[1], lines[0][1]) for l in reach)


def test_the_report_finds_the_lines_no_route_follows_and_the_shipped_arm_follows_every_line():
    reports = {r.line: r for r in line_reports(make_config(U04))}
    assert all(r.reachable == 1.0 for r in reports.values())
    assert {k for k, r in reports.items() if not r.followed} == {"1 -> 2", "2 -> 3"}
    for k in ("1 -> 2", "2 -> 3"):
        assert reports[k].route_deg == math.inf and reports[k].held < 1.0 and math.isfinite(reports[k].floor_deg)
    for r in reports.values():
        if r.followed:
            assert r.held == 1.0 and r.route_deg >= r.floor_deg - 1e-12
    assert reports["0 -> 1"].floor_deg > 20.0     # followed, but the curvate posture cannot be held
    text = "\n".join(report_table(list(reports.values()), 4))
    assert "5 of 7 lines are followed" in text and "no route found follows: 1 -> 2, 2 -> 3" in text
    assert "above the postural bound of converged (4.24 deg): 0 -> 1" in text
    shipped = line_reports(load_config(config_file("seed_3joint_chained.yaml")))
    assert len(shipped) == 9 and all(r.followed and r.reachable == 1.0 for r in shipped)


def test_a_target_beyond_reach_is_reported_as_not_reachable_and_nothing_is_searched_on_its_line():
    cfg = make_config({**U04, "targets": [[7.4889, -16.7087], [40.0, 0.0]]})
    r = {x.line: x for x in line_reports(cfg)}
    assert r["0 -> 1"].reachable < 1.0 and not r["0 -> 1"].followed and r["0 -> 1"].floor_deg == math.inf
    assert "not every point reachable within the stops: 0 -> 1, 1 -> 0" in "\n".join(report_table(list(r.values()), 4))


def test_the_files_hold_every_line_and_the_cli_prints_the_table(tmp_path, capsys):
    from artforms_ros.cli.main import main

    cfg_path = tmp_path / "u04.yaml"
    import yaml

    cfg_path.write_text(yaml.safe_dump({"artforms": U04}))
    assert main(["lines", "--config", str(cfg_path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "no route found follows: 1 -> 2, 2 -> 3" in out and "lines.png" in out
    rows = json.loads((tmp_path / "out" / "lines.json").read_text())
    assert [r["line"] for r in rows][:2] == ["home -> 0", "0 -> 1"] and rows[2]["route_deg"] is None
    assert (tmp_path / "out" / "lines.csv").read_text().count("\n") == 8
    assert (tmp_path / "out" / "lines.png").read_bytes()[:4] == b"\x89PNG"
    files = write_line_reports(line_reports(make_config(U04)), tmp_path / "again", make_config(U04))
    assert [f.name for f in files] == ["lines.csv", "lines.json", "lines.png"]


def test_a_configuration_without_targets_is_refused_with_what_to_give(tmp_path, capsys):
    """`targets: []` (or NaN coordinates) stop `artforms lines` with the configuration's own error
    (exit 2) before anything is searched or written."""
    import yaml

    from artforms_ros.cli.main import main

    for bad, say in (([], "non-empty list"), ([[float("nan"), 1.0]], "targets")):
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump({"artforms": {**U04, "targets": bad}}))
        assert main(["lines", "--config", str(path), "--out", str(tmp_path / "out")]) == 2
        assert say in capsys.readouterr().err
        assert not (tmp_path / "out").exists()
