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

from artforms_ros.core.resolved_rate import _dls_step
from artforms_ros.core.cmac import CMAC, CMACConfig, _cmac_lookup, _cmac_lookup_learn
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
    """cmac_lookup over every row of ``xs`` inside one compiled loop (the per-lookup cost without Python).

    weights, bitmap, tables   the memory (as cmac_lookup)
    xs              float64[k, d]  the inputs
    addr, act       scratch
    out             float64[m]     out: the last response
    """
    for s in range(xs.shape[0]):
        _cmac_lookup(weights, bitmap, tables, xs[s], addr, act, out)


@njit(cache=True)
def _kernel_loop_learn(weights, bitmap, counts, tables, xs, ts, eta, addr, act, work, out):
    """cmac_lookup_learn over every row of ``xs`` inside one compiled loop.

    weights, bitmap, counts, tables   the memory (as cmac_lookup_learn)
    xs              float64[k, d]  the inputs
    ts              float64[k, m]  the targets
    eta             float          learning rate
    addr, act, work  scratch
    out             float64[m]     out: the last response
    """
    for s in range(xs.shape[0]):
        _cmac_lookup_learn(weights, bitmap, counts, tables, xs[s], ts[s], eta, addr, act, out, work)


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
        _cmac_lookup(w, bm, tab, x, addr, act, out)

    def learn_call() -> None:
        _cmac_lookup_learn(w, bm, cnt, tab, x, t, 0.5, addr, act, out, work)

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
    """Steps per second of the fused in-process loop (kinematic plant) of a trained planner, over
    the segments the LTM ran alone: a segment with a heuristic step (the stall detour, the guard,
    a reconfiguration: each model-based and slower) is timed apart, so ``steps_per_second`` times
    trained steps only; ``heuristic_steps`` and ``all_steps_per_second`` say what was left out."""
    cfg = planner.cfg
    targets = [t for t in cfg["targets"] if planner.arm.reachable(t)]
    theta = planner.arm.clamp(planner.home)
    heur = steps = clean_steps = 0
    clean_wall = 0.0
    t_all = time.perf_counter()
    for _ in range(passes):
        for tg in targets:
            if cfg["restart_mode"] == 0:
                theta = planner.arm.clamp(planner.home)
            t0 = time.perf_counter()
            planner.begin_segment(planner.arm.hand(theta), tg)
            _, s = planner.run_kinematic_segment(theta, tg)
            dt = time.perf_counter() - t0
            h = int(planner.acc[1])
            heur += h
            steps += s
            if h == 0:
                clean_steps += s
                clean_wall += dt
    wall = time.perf_counter() - t_all
    return {"steps": steps, "steps_per_second": clean_steps / clean_wall if clean_wall > 0 else float("nan"),
            "trained_steps": clean_steps, "all_steps_per_second": steps / wall, "heuristic_steps": heur}


def bench_split_step(planner: ArtformsPlanner, steps: int = 2000, blocks: int = 5) -> float:
    """Microseconds per step of the split path PRIM runs around an external plant (propose, the
    command clamped on the arm model, observe; begin_segment / end_segment per segment, so the
    per-segment costs are in), a trained planner, chained round its targets: the median over
    ``blocks`` blocks of ``steps`` steps after one warm-up block. PRIM's own cost per planning
    step without DDS, messages or the node."""
    cfg = planner.cfg
    arm = planner.arm
    targets = [t for t in cfg["targets"] if arm.reachable(t)]
    theta = arm.clamp(planner.home)
    k = 0
    per_step = []
    for b in range(blocks + 1):
        n = 0
        t0 = time.perf_counter()
        while n < steps:
            tg = targets[k % len(targets)]
            k += 1
            planner.begin_segment(arm.hand(theta), tg)
            for _ in range(int(cfg["max_steps_per_segment"])):
                h = arm.hand(theta)
                if planner.reached(h):
                    break
                prop = planner.propose(theta, h)
                new = arm.clamp(prop.command)
                planner.observe(theta, h, new, arm.hand(new), prop)
                theta = new
                n += 1
            planner.end_segment(planner.reached(arm.hand(theta)), segment=k, target_index=0, wall_time_s=0.0)
        if b > 0:
            per_step.append((time.perf_counter() - t0) / max(n, 1) * 1e6)
    return float(np.median(per_step))


def bench_dls(n: int) -> dict[str, float]:
    links = np.full(n, 37.0 / n)
    theta = np.radians(np.r_[90.0, np.full(n - 1, 150.0)])
    pts, jac, out = np.zeros((n + 1, 2)), np.zeros((2, n)), np.zeros(n)
    us = _median_per_call(lambda: _dls_step(theta, links, 0.6, 0.8, 0.5, pts, jac, out))
    return {f"dls_step_{n}joint_us": us}


def _scaling_config(n: int):
    """The n-joint arm of the scaling rows: 20 joints by the configuration rule (links of 37 / 20
    lu, stops [10, 210] deg, the rule's home) on the 3-joint task's eight targets; 50 joints the
    shipped arm_50joint_chained (the same targets)."""
    if n == 50:
        return load_config(config_file("arm_50joint_chained.yaml"))
    from artforms_ros.core.arm_config import arm_configuration

    values = arm_configuration([37.0 / n] * n)
    values["targets"] = [list(t) for t in load_config(config_file("seed_3joint_chained.yaml"))["targets"]]
    return make_config(values, source=f"the {n}-joint scaling arm")


def bench_scaling(trained: dict[int, ArtformsPlanner] | None = None, quick: bool = False) -> dict[str, Any]:
    """How the cost grows with the arm: for 3, 9, 20 and 50 joints, the memory a trained planner
    holds (vectors used, MB allocated for the LTM's weights, bitmap and counts) and, for 20 and 50
    joints (3 and 9 have their own rows), trained steps per second in-process and the DLS step.
    ``trained``: planners already trained for some n (the 3- and 9-joint rows')."""
    out: dict[str, Any] = {}
    planners = dict(trained or {})
    for n in (3, 9, 20, 50):
        p = planners.get(n)
        if p is None:
            p = run_experiment(_scaling_config(n), segments=150 if quick else 300, progress=False, plots=False).planner
            r = bench_planner(p, passes=3 if quick else 10)
            out[f"planner_{n}joint_trained_steps_per_second"] = r["steps_per_second"]
            out[f"planner_{n}joint_heuristic_steps_during_bench"] = r["heuristic_steps"]
            out.update(bench_dls(n))
        ltm = p.ltm
        out[f"planner_{n}joint_memory_vectors"] = ltm.memory_vectors()
        out[f"planner_{n}joint_memory_mb"] = (ltm.weights.nbytes + ltm.bitmap.nbytes + ltm.counts.nbytes) / 1e6
    return out


def bench_ikpy(res: dict[str, Any] | None = None) -> dict[str, Any]:
    """ikpy (an IK library from PyPI) on the 3- and 9-joint task (``studies/ik_compare.py``): ms per
    target, us per hand step along the line, targets reached, the largest joint change between
    steps; with ``res`` holding this run's DLS step and trained planner figures, the ratio of ikpy's
    step to each (how many of theirs one of its costs). ``{"ikpy": IKPY_MISSING}`` without ikpy."""
    from artforms_ros.studies.ik_compare import IKPY_MISSING, ikpy_on_task

    try:
        import ikpy  # noqa: F401
    except ImportError:
        return {"ikpy": IKPY_MISSING}
    res = res or {}
    out: dict[str, Any] = {}
    for n, name in ((3, "seed_3joint_chained.yaml"), (9, "seed_9joint_uncurl.yaml")):
        r = ikpy_on_task(load_config(config_file(name)))
        out["ikpy_version"] = r.pop("version")
        out.update({f"ikpy_{n}joint_{k}": v for k, v in r.items()})
        if f"dls_step_{n}joint_us" in res:
            out[f"ikpy_{n}joint_step_vs_dls_step"] = r["step_us"] / res[f"dls_step_{n}joint_us"]
        rate = res.get(f"planner_{n}joint_trained_steps_per_second", 0.0)
        if rate > 0:
            out[f"ikpy_{n}joint_step_vs_planner_step"] = r["step_us"] * rate / 1e6
    return out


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


DDS_CASES = (("kinematic", False), ("kinematic", True), ("dynamic", False), ("dynamic", True))


def bench_two_arms(segments: int = 200, plant: str = "kinematic") -> list[dict[str, Any]]:
    """Two hierarchies at once on this machine (each its own three processes on a domain of its
    own, no recorder): :func:`bench_hierarchy`'s figures of each, started together. How the
    figure of one arm holds when a second shares the machine."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2, thread_name_prefix="artforms-bench-arm") as pool:
        runs = [pool.submit(bench_hierarchy, segments=segments, record=False, plant=plant) for _ in range(2)]
        return [f.result() for f in runs]


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def bench_dds(quick: bool = False, repeats: int | None = None, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Planning steps per second of the full hierarchy (three processes over DDS on this
    machine), on the kinematic and the dynamic arm, without and with the recorder, and two
    kinematic arms at once (``kinematic_two_arms``: the median arm's figure, and ``_total``, both
    together; :func:`bench_two_arms`); 200 segments from an empty memory, each case ``repeats``
    times (3; quick: 1).

    The runs go in rounds, each round a ping-pong (:mod:`artforms_ros.ros.pingpong`, the
    transport's own limit: one JointState each way per exchange) and then the four cases, so
    every case meets the load of the machine as often as the others. Each figure is reported as
    the median over the rounds with its spread (``_min``, ``_max``), and as a fraction of the
    same round's ping-pong (``_of_pingpong``, the median of the per-round fractions): a planning
    step needs at least one exchange, so 1.0 is the transport's limit, and the fraction holds
    where the machine's load moves the absolute figure."""
    try:
        import rclpy  # noqa: F401
    except ImportError as e:  # no rclpy on this machine
        return {"dds_error": f"rclpy unavailable: {e}"}
    from artforms_ros.run.transport_limit import measure_pingpong

    rounds = max(1, int(repeats if repeats is not None else (1 if quick else 3)))
    say = progress or (lambda _m: None)
    ping: list[float] = []
    rtt: list[float] = []
    per_case: dict[str, dict[str, list]] = {}
    for r in range(rounds):
        pp = measure_pingpong(1000 if quick else 3000)
        ping.append(pp["pingpong_exchanges_per_second"])
        rtt.append(pp["pingpong_round_trip_median_us"])
        say(f"round {r + 1}/{rounds}: ping-pong {ping[-1]:.0f} exchanges/s")
        for plant, record in DDS_CASES:
            res = bench_hierarchy(segments=60 if quick else 200, record=record, plant=plant)
            tag = f"{plant}_" + ("with_recorder" if record else "no_recorder")
            c = per_case.setdefault(tag, {"rate": [], "e2e": [], "frac": [], "done": []})
            c["rate"].append(res["dds_steps_per_second"])
            c["e2e"].append(res["dds_end_to_end_steps_per_second"])
            c["frac"].append(res["dds_steps_per_second"] / ping[-1])
            c["done"].append(f"{res['dds_completed_segments']}/{res['dds_segments']}")
            say(f"round {r + 1}/{rounds}: {tag} {c['rate'][-1]:.0f} steps/s ({c['frac'][-1]:.2f} of the ping-pong)")
        arms = bench_two_arms(segments=60 if quick else 200)      # two kinematic arms at once, no recorder
        c = per_case.setdefault("kinematic_two_arms", {"rate": [], "e2e": [], "frac": [], "done": [], "total": []})
        rates = [a["dds_steps_per_second"] for a in arms]
        c["rate"].append(statistics.median(rates))
        c["total"].append(sum(rates))
        c["e2e"].append(statistics.median(a["dds_end_to_end_steps_per_second"] for a in arms))
        c["frac"].append(c["rate"][-1] / ping[-1])
        c["done"].append(",".join(f"{a['dds_completed_segments']}/{a['dds_segments']}" for a in arms))
        say(f"round {r + 1}/{rounds}: two kinematic arms at once {rates[0]:.0f} and {rates[1]:.0f} steps/s")
    sp = _spread(ping)
    out: dict[str, Any] = {"dds_rounds": rounds,
                           "dds_pingpong_exchanges_per_second": sp["median"],
                           "dds_pingpong_exchanges_per_second_min": sp["min"],
                           "dds_pingpong_exchanges_per_second_max": sp["max"],
                           "dds_pingpong_round_trip_median_us": statistics.median(rtt)}
    for tag, c in per_case.items():
        sp = _spread(c["rate"])
        out[f"dds_{tag}_steps_per_second"] = sp["median"]
        out[f"dds_{tag}_steps_per_second_min"] = sp["min"]
        out[f"dds_{tag}_steps_per_second_max"] = sp["max"]
        out[f"dds_{tag}_of_pingpong"] = statistics.median(c["frac"])
        out[f"dds_{tag}_end_to_end_steps_per_second"] = statistics.median(c["e2e"])
        out[f"dds_{tag}_completed_segments"] = " ".join(c["done"])
        if "total" in c:     # the two arms' steps per second together
            out[f"dds_{tag}_total_steps_per_second"] = statistics.median(c["total"])
    return out


def profile_hierarchy(out: str | os.PathLike, plant: str = "dynamic", record: bool = True, segments: int = 200,
                      top: int = 25) -> dict[str, Any]:
    """One hierarchy run with every node process under cProfile (``node_main.PROFILE_ENV``):
    ``out/<node>_<pid>.pstats`` per process, and ``out/profile.md``: per process its profiled
    time and the functions with the most own time (cProfile slows Python code more than C, so
    the shares say where the time goes, the steps/s of this run are not the bench's)."""
    import io
    import pstats

    from artforms_ros.core.paths import write_text_atomic
    from artforms_ros.ros.node_main import PROFILE_ENV

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.pstats"):
        old.unlink()
    before = os.environ.get(PROFILE_ENV)
    os.environ[PROFILE_ENV] = str(out.resolve())
    try:
        res = bench_hierarchy(segments=segments, record=record, plant=plant)
    finally:
        if before is None:
            del os.environ[PROFILE_ENV]
        else:
            os.environ[PROFILE_ENV] = before
    lines = [f"# Profile: the hierarchy over DDS, {plant} arm, {'with' if record else 'without'} the recorder, "
             f"{segments} segments", "",
             f"`artforms bench --profile {out}`: {res['dds_total_steps']} planning steps, "
             f"{res['dds_steps_per_second']:.0f} steps/s under the profiler.", ""]
    summary: dict[str, Any] = {"profile_steps": res["dds_total_steps"],
                               "profile_steps_per_second": res["dds_steps_per_second"]}
    for f in sorted(out.glob("*.pstats")):
        st = pstats.Stats(str(f))
        total = st.total_tt
        proc = f.stem.rsplit("_", 1)[0]
        summary[f"profile_{proc}_s"] = total
        summary[f"profile_{proc}_us_per_step"] = total / max(1, res["dds_total_steps"]) * 1e6
        rows = sorted(st.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]   # (cc, nc, tt, ct, callers)
        lines += [f"## {proc} ({total:.2f} s profiled, {total / max(1, res['dds_total_steps']) * 1e6:.0f} us per "
                  "planning step)", "", "| own time (s) | share | calls | cumulative (s) | function |", "|---|---|---|---|---|"]
        for (file, line, fn), (_cc, nc, tt, ct, _callers) in rows:
            where = f"{Path(file).name}:{line}" if line else file
            lines.append(f"| {tt:.3f} | {tt / total:.1%} | {nc} | {ct:.3f} | `{fn}` ({where}) |")
        lines.append("")
        buf = io.StringIO()
        pstats.Stats(str(f), stream=buf).sort_stats("cumulative").print_stats(40)
        write_text_atomic(f.with_suffix(".txt"), buf.getvalue())
    write_text_atomic(out / "profile.md", "\n".join(lines) + "\n")
    return summary


def run_bench(quick: bool = False, hierarchy: bool = True, *, repeats: int | None = None, in_process: bool = True,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every figure: the in-process kernels and planner (unless ``in_process`` is False) and the
    hierarchy over DDS (unless ``hierarchy`` is False; ``repeats`` rounds, see :func:`bench_dds`)."""
    res: dict[str, Any] = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
                           "python": platform.python_version(), "cpus": os.cpu_count() or 0}
    if in_process:
        res.update(_bench_in_process(quick))
    if hierarchy:
        res.update(bench_dds(quick, repeats, progress))
    return res


def _bench_in_process(quick: bool) -> dict[str, Any]:
    res: dict[str, Any] = {}
    res.update(bench_cmac("rectangular"))
    res.update(bench_cmac("tapered"))
    p3 = _trained_planner(None, str(config_file("seed_3joint_chained.yaml")), 200 if quick else 400)
    r3 = bench_planner(p3, passes=10 if quick else 40)
    res["planner_3joint_trained_steps_per_second"] = r3["steps_per_second"]
    res["planner_3joint_heuristic_steps_during_bench"] = r3["heuristic_steps"]
    res["planner_3joint_trained_steps_timed"] = r3["trained_steps"]
    res["planner_3joint_split_step_us"] = bench_split_step(p3, steps=500 if quick else 2000)
    p9 = _trained_planner(None, str(config_file("seed_9joint_uncurl.yaml")), 200 if quick else 300)
    r9 = bench_planner(p9, passes=5 if quick else 20)
    res["planner_9joint_trained_steps_per_second"] = r9["steps_per_second"]
    res["planner_9joint_heuristic_steps_during_bench"] = r9["heuristic_steps"]
    res["planner_9joint_trained_steps_timed"] = r9["trained_steps"]
    res["planner_9joint_all_steps_per_second"] = r9["all_steps_per_second"]
    res["planner_9joint_split_step_us"] = bench_split_step(p9, steps=500 if quick else 2000)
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
    res["planner_9joint_rule_trained_steps_timed"] = r9r["trained_steps"]
    res.update(bench_dls(3))
    res.update(bench_dls(9))
    res.update(bench_scaling({3: p3, 9: p9}, quick))
    res.update(bench_ikpy(res))
    from servo_sim.tracking_bench import measure_speed

    sp = measure_speed(9, sim_seconds=10.0 if quick else 20.0)
    res["servo_9joint_1khz_realtime_factor"] = sp["speed_factor"]
    return res
