"""studies.bench: `artforms bench --quick --no-dds` reports every in-process figure, and the split
step (PRIM's own cost per planning step) is measured on a trained planner."""

import json
import math

from artforms_ros.cli.main import main

def test_bench_quick_reports_every_figure(capsys):
    assert main(["bench", "--quick", "--json", "--no-dds"]) == 0
    res = json.loads(capsys.readouterr().out)
    for k in ("cmac_rectangular_compiled_lookup_us", "cmac_rectangular_compiled_in_loop_lookup_learn_us",
              "cmac_tapered_numpy_lookup_learn_us", "planner_3joint_trained_steps_per_second",
              "planner_9joint_trained_steps_per_second", "dls_step_3joint_us", "servo_9joint_1khz_realtime_factor",
              "planner_3joint_split_step_us", "planner_9joint_split_step_us",
              # how the cost grows with the arm, and ikpy beside the planner (the compare extra)
              "planner_20joint_trained_steps_per_second", "planner_50joint_trained_steps_per_second",
              "dls_step_50joint_us", "ikpy_3joint_step_us", "ikpy_9joint_target_ms", "ikpy_3joint_step_vs_planner_step"):
        assert res[k] > 0, k
    vectors = [res[f"planner_{n}joint_memory_vectors"] for n in (3, 9, 20, 50)]
    mb = [res[f"planner_{n}joint_memory_mb"] for n in (3, 9, 20, 50)]
    assert all(v > 0 for v in vectors) and all(m > 0 for m in mb), (vectors, mb)


def test_the_split_step_is_timed_on_a_trained_planner_round_its_targets():
    from artforms_ros.core.config import load_config
    from artforms_ros.core.paths import config_file
    from artforms_ros.studies.bench import bench_split_step
    from artforms_ros.studies.experiment import run_experiment

    pl = run_experiment(load_config(config_file("seed_3joint_chained")), segments=40, plots=False,
                        progress=False).planner
    before = pl.total_steps
    us = bench_split_step(pl, steps=50, blocks=2)
    assert math.isfinite(us) and us > 0
    assert pl.total_steps - before >= 3 * 50              # the warm-up block and two timed blocks ran


def test_two_arms_run_at_once_each_on_a_domain_of_its_own():
    """bench_two_arms: two hierarchies started together (threads, each run_hierarchy on a leased
    domain of its own) both finish every segment and report their own figures."""
    from artforms_ros.studies.bench import bench_two_arms

    arms = bench_two_arms(segments=8)
    assert len(arms) == 2
    for a in arms:
        assert a["dds_completed_segments"] == 8 and a["dds_segments"] == 8, a
        assert a["dds_total_steps"] > 8 and a["dds_steps_per_second"] > 0
