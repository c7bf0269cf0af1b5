"""`artforms bench`: speed figures measured in one run on this machine (medians).

Targets (issue "Core"): compiled CMAC lookup+learn <= 2 us median; planner >= 50,000 trained
steps/s for 3 joints in-process. These are reported, never asserted in unit tests.
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numba import njit

from artforms_ros.studies.baseline import dls_step
from artforms_ros.core.cmac import CMAC, CMACConfig, cmac_lookup, cmac_lookup_learn
from artforms_ros.core.config import load_config, make_config
from artforms_ros.studies.experiment import run_experiment
from artforms_ros.core.paths import DEFAULT_CONFIG, config_file
from artforms_ros.core.planner import ArtformsPlanner


def _median_per_call(fn: Callable[[], None], calls: int = 2000, repeats: int = 15) -> float:
    """Median over `repeats` batches of the mean time of one call, in microseconds."""
    fn()
    per = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        per.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(per)


@njit(cache=True)
def _kernel_loop_lookup(weights, bitmap, tables, xs, addr, act, out):
    for s in range(xs.shape[0]):
        cmac_lookup(weights, bitmap, tables, xs[s], addr, act, out)


@njit(cache=True)
def _kernel_loop_learn(weights, bitmap, counts, tables, xs, ts, eta, addr, act, work, out):
    for s in range(xs.shape[0]):
        cmac_lookup_learn(weights, bitmap, counts, tables, xs[s], ts[s], eta, addr, act, out, work)


def _median_kernel(fn: Callable[[], None], n: int, repeats: int = 15) -> float:
    fn()
    per = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        per.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(per)


def bench_cmac(field: str = "rectangular") -> dict[str, float]:
    cfg = CMACConfig(input_dims=5, output_dims=3, quantization=(0.04, 0.04, math.radians(0.8), math.radians(0.8),
                     math.radians(0.8)), generalization=64, memory_size=20000, field=field)
    c = CMAC(cfg)
    rng = np.random.default_rng(0)
    xs = np.column_stack([rng.uniform(-1, 1, (4096, 2)), rng.uniform(1.5, 3.0, (4096, 3))])
    ts = rng.normal(size=(4096, 3))
    x, t = xs[0].copy(), ts[0].copy()
    addr, act = np.zeros(64, dtype=np.int64), np.zeros(64)
    out, work = np.zeros(3), np.zeros(3)
    w, bm, cnt, tab = c.weights, c.bitmap, c.counts, c.tables

    def lookup_call() -> None:
        cmac_lookup(w, bm, tab, x, addr, act, out)

    def learn_call() -> None:
        cmac_lookup_learn(w, bm, cnt, tab, x, t, 0.5, addr, act, out, work)

    res = {
        "numpy_lookup_us": _median_per_call(lambda: c.lookup_numpy(x), calls=300),
        "numpy_lookup_learn_us": _median_per_call(lambda: (c.lookup_numpy(x), c.learn_numpy(x, t, 0.5)), calls=300),
        "compiled_lookup_us": _median_per_call(lookup_call),
        "compiled_lookup_learn_us": _median_per_call(learn_call),
        "compiled_in_loop_lookup_us": _median_kernel(lambda: _kernel_loop_lookup(w, bm, tab, xs, addr, act, out),
                                                     len(xs)),
        "compiled_in_loop_lookup_learn_us": _median_kernel(
            lambda: _kernel_loop_learn(w, bm, cnt, tab, xs, ts, 0.5, addr, act, work, out), len(xs)),
    }
    return {f"cmac_{field}_{k}": v for k, v in res.items()}


def _trained_planner(cfg_values: dict[str, Any] | None, config_path: str | None, segments: int) -> ArtformsPlanner:
    cfg = load_config(config_path) if config_path else make_config(cfg_values)
    return run_experiment(cfg, segments=segments, progress=False, plots=False).planner


def bench_planner(planner: ArtformsPlanner, passes: int = 20) -> dict[str, float]:
    """Trained steps per second of the fused in-process loop (kinematic plant)."""
    cfg = planner.cfg
    targets = [t for t in cfg["targets"] if planner.arm.reachable(t)]
    theta = planner.arm.clamp(planner.home)
    heur_before = 0
    steps = 0
    t0 = time.perf_counter()
    for _ in range(passes):
        for tg in targets:
            if cfg["restart_mode"] == 0:
                theta = planner.arm.clamp(planner.home)
            planner.begin_segment(planner.arm.hand(theta), tg)
            _, s = planner.run_kinematic_segment(theta, tg)
            heur_before += int(planner.acc[1])
            steps += s
    wall = time.perf_counter() - t0
    return {"steps": steps, "steps_per_second": steps / wall, "heuristic_steps": heur_before}


def bench_dls(n: int) -> dict[str, float]:
    links = np.full(n, 37.0 / n)
    theta = np.radians(np.r_[90.0, np.full(n - 1, 150.0)])
    pts, jac, out = np.zeros((n + 1, 2)), np.zeros((2, n)), np.zeros(n)
    us = _median_per_call(lambda: dls_step(theta, links, 0.6, 0.8, 0.5, pts, jac, out))
    return {f"dls_step_{n}joint_us": us}


def bench_hierarchy(config: str | os.PathLike = DEFAULT_CONFIG, segments: int = 80, *, record: bool = False,
                    domain_id: int | None = None, out_dir: str | os.PathLike | None = None,
                    plant: str = "dynamic") -> dict[str, Any]:
    """Planning steps per second of the full hierarchy over DDS (three processes, optionally
    with the recorder), from PRIM's own counters: steps / active stepping time (PRIM's
    summary.json). Also the run's wall time and the end-to-end rate including TASK's target
    turn-around."""
    import shutil
    import tempfile

    from artforms_ros.run.launcher import run_hierarchy

    tmp = Path(tempfile.mkdtemp(prefix="artforms_bench_")) if out_dir is None else Path(out_dir)
    try:
        res = run_hierarchy(config, segments=segments, record=(tmp / "bag") if record else False,
                            out_dir=tmp / "out", domain_id=domain_id, progress=False,
                            node_params={"artforms_prim": {"marker_rate": 10.0}, "servo_sim": {"plant": plant}},
                            timeout_s=300)
        s = res.summary
        elapsed = float(res.task.get("elapsed_s", float("nan")))
        return {
            "dds_steps_per_second": float(s["steps_per_second"]),
            "dds_total_steps": int(s["total_steps"]),
            "dds_active_time_s": float(s["wall_time_s"]),
            "dds_segments": int(s["segments"]),
            "dds_completed_segments": int(s["completed_segments"]),
            "dds_task_elapsed_s": elapsed,
            "dds_end_to_end_steps_per_second": float(s["total_steps"]) / elapsed if elapsed > 0 else float("nan"),
            "dds_recording": bool(record),
            "dds_run_wall_time_s": res.wall_time_s,
        }
    finally:
        if out_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)


def bench_dds(quick: bool = False) -> dict[str, Any]:
    """Planning steps per second of the full hierarchy (three processes over DDS on this
    machine), on the kinematic and the dynamic arm, without and with the recorder; 200 segments
    from an empty memory."""
    try:
        import rclpy  # noqa: F401
    except ImportError as e:  # no rclpy on this machine
        return {"dds_error": f"rclpy unavailable: {e}"}
    out: dict[str, Any] = {}
    for plant, record in (("kinematic", False), ("kinematic", True), ("dynamic", False), ("dynamic", True)):
        r = bench_hierarchy(segments=60 if quick else 200, record=record, plant=plant)
        tag = f"{plant}_" + ("with_recorder" if record else "no_recorder")
        out[f"dds_{tag}_steps_per_second"] = r["dds_steps_per_second"]
        out[f"dds_{tag}_end_to_end_steps_per_second"] = r["dds_end_to_end_steps_per_second"]
        out[f"dds_{tag}_completed_segments"] = f"{r['dds_completed_segments']}/{r['dds_segments']}"
    return out


def run_bench(quick: bool = False, hierarchy: bool = True) -> dict[str, Any]:
    res: dict[str, Any] = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
                           "python": platform.python_version()}
    res.update(bench_cmac("rectangular"))
    res.update(bench_cmac("tapered"))
    p3 = _trained_planner(None, str(config_file("seed_3joint_chained.yaml")), 200 if quick else 400)
    r3 = bench_planner(p3, passes=10 if quick else 40)
    res["planner_3joint_trained_steps_per_second"] = r3["steps_per_second"]
    res["planner_3joint_heuristic_steps_during_bench"] = r3["heuristic_steps"]
    p9 = _trained_planner(None, str(config_file("seed_9joint_uncurl.yaml")), 200 if quick else 300)
    r9 = bench_planner(p9, passes=5 if quick else 20)
    res["planner_9joint_trained_steps_per_second"] = r9["steps_per_second"]
    res["planner_9joint_heuristic_steps_during_bench"] = r9["heuristic_steps"]
    # the same arm under the configuration rule's primary-task keys (arm_config.derived_config):
    # the postural step projected into the hand's null space, steps aimed back onto the line,
    # posture corrections at the rate of the hand, the detour
    from artforms_ros.core.arm_config import PRIMARY_TASK_KEYS, derived_config

    rule = {k: derived_config(9)[k] for k in PRIMARY_TASK_KEYS}
    p9r = _trained_planner(dict(load_config(config_file("seed_9joint_uncurl.yaml")), **rule), None,
                           200 if quick else 300)
    r9r = bench_planner(p9r, passes=5 if quick else 20)
    res["planner_9joint_rule_trained_steps_per_second"] = r9r["steps_per_second"]
    res["planner_9joint_rule_heuristic_steps_during_bench"] = r9r["heuristic_steps"]
    res.update(bench_dls(3))
    res.update(bench_dls(9))
    from servo_sim.tracking_bench import measure_speed

    sp = measure_speed(9, sim_seconds=10.0 if quick else 20.0)
    res["servo_9joint_1khz_realtime_factor"] = sp["speed_factor"]
    if hierarchy:
        res.update(bench_dds(quick))
    return res
