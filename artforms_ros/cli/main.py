"""The `artforms` command.

    artforms experiment --config FILE [--segments N] [--out DIR] [--seed S] [--cmac-seed S] [--window W]
    artforms bench [--json] [--quick] [--repeats N] [--dds-only | --no-dds]
    artforms params
    artforms config --links L1 L2 ... [--min-deg ...] [--max-deg ...] [--home-deg ...] [--targets K] --out FILE
    artforms reproduce [--out DIR] [--quick] [--only artforms1|adaptive_critic|training_modes]
    artforms compare [--config FILE] [--segments N] [--null-gain G] [--start curvate|folded|config]
    artforms robustness [--out DIR] [--seed S] [--segments N] [--workers W] ...
    artforms stability RUN_DIR|metrics.csv [--window 500] [--joints N]
    artforms servo-bench [--out DIR] [--joints 3 6] ...
    artforms run ...          (the ROS hierarchy; see `artforms run --help`)
    artforms playback BAG --out OUT.npz [--memory IN.npz] [--config FILE] ...
    artforms bag info|check|recover BAG
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Sequence

from artforms_ros.core.errors import ArtformsError


def _cmd_experiment(a: argparse.Namespace) -> int:
    from artforms_ros.core.config import load_config
    from artforms_ros.core.config import require_targets
    from artforms_ros.core.metrics import summary_lines
    from artforms_ros.core.paths import config_file
    from artforms_ros.core.run_dir import missing_dirs, prepare_out_dir, remove_empty
    from artforms_ros.studies.experiment import run_experiment

    overrides = {}
    if a.seed is not None:
        overrides["seed"] = a.seed
    if a.cmac_seed is not None:
        overrides["cmac_seed"] = a.cmac_seed
    cfg = load_config(config_file(a.config), overrides)
    require_targets(cfg, "experiment")       # before anything is written
    out = Path(a.out)
    made = missing_dirs(out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        resumed = prepare_out_dir(out, resume=a.resume, force=a.force)
    except BaseException:
        remove_empty(made)      # a refused run leaves the file system as it found it
        raise
    if resumed and not a.quiet:
        print(f"resuming {out}: {resumed}", file=sys.stderr)
    res = run_experiment(cfg, segments=a.segments, out_dir=out, progress=not a.quiet, resume=bool(resumed))
    lines = stability_lines(res.earlier_rows + res.rows, cfg.n, a.window)
    (out / "stability.md").write_text("\n".join(lines) + "\n")
    if a.json:
        print(json.dumps(res.summary, indent=2, sort_keys=True))
    elif not a.quiet:
        print("\n".join(summary_lines(res.summary)))
        print()
        print("\n".join(lines))
    print(f"wrote {out / 'metrics.csv'}, {out / 'summary.json'}, {out / 'memory.npz'}, {out / 'stability.md'} "
          f"and PNG plots to {out}")
    return 0


def _cmd_sweep(a: argparse.Namespace) -> int:
    import os

    from artforms_ros.studies.sweep import parse_grid, run_sweep

    grid = parse_grid(a.grid)
    res = run_sweep(Path(a.out), grid, config=a.config, seeds=a.seeds, segments=a.segments,
                    fixed=parse_settings(a.set), workers=a.workers or os.cpu_count(), scheduler=a.scheduler)
    rows = res["rows"]
    stable = sum(r["stable"] == "True" for r in rows)
    print(f"sweep: {len(rows)} runs in {res['results']} ({res['ran']} run now), {stable} converged and stable")
    if res["plots"]:
        print("heat maps: " + ", ".join(str(p) for p in res["plots"]))
    return 0


def _cmd_view(a: argparse.Namespace) -> int:
    from artforms_ros.core.config import load_config
    from artforms_ros.core.paths import config_file
    from artforms_ros.studies.view import view_data, view_source, write_view

    src = view_source(a.bag, config=a.config, namespace=a.namespace, joint_names=names_list(a.joint_names),
                      joint_states_topic=a.joint_states_topic, metrics=a.metrics)
    cfg = load_config(config_file(src.config))
    data = view_data(src.bag, cfg, joint_names=src.joint_names, namespace=src.namespace,
                     joint_states_topic=src.joint_states_topic)
    window = None
    if a.segments:
        first, sep, last = a.segments.partition(":")
        try:
            window = (int(first), int(last) if sep else int(first))
        except ValueError:
            raise ArtformsError(f"--segments takes FIRST:LAST (segment numbers from 0), got {a.segments!r}") from None
    out = write_view(data, a.out, metrics=src.metrics, frames=a.frames, fps=a.fps, segments=window, title=a.title)
    print(f"wrote {out} from {data.t_s[-1]:.1f} s of motion, {len(data.targets)} targets and "
          f"{len(data.obstacles)} obstacles in {src.bag}" + (f" (the run in {src.run_dir})" if src.run_dir else ""))
    return 0


def _cmd_robustness(a: argparse.Namespace) -> int:
    from artforms_ros.studies.robustness import run_suite

    out = a.out or ("runs/robustness" if a.family == "curvate" else f"runs/robustness_{a.family}")
    s = run_suite(Path(out), seed=a.seed, segments=a.segments, joints=a.joints, arms_per_n=a.arms_per_n,
                  seeds_per_arm=a.seeds_per_arm, workers=a.workers, family=a.family,
                  overrides=parse_settings(a.set), scheduler=a.scheduler)
    print(f"{s['family']} family, {s['runs']} runs on {s['arms']} arms: converged {s['fraction_converged']:.1%}, "
          f"converged and stable {s['fraction_stable']:.1%}, median segments to converge "
          f"{s['median_segments_to_converge']}")
    if "comparator_completes" in s:
        print(f"with the fixed postural bound: stable {s['fraction_stable_fixed_bound']:.1%}; the DLS comparator "
              f"completes {s['comparator_completes']} runs, the planner every segment of the last 500 in "
              f"{s['all_completed_where_comparator_does']} of them")
    print(f"wrote {Path(out) / 'results.csv'}, report.md, fraction_vs_n.png, summary.json")
    return 0


def stability_lines(rows, n: int | None, window: int) -> list[str]:
    """The windowed stability table (per ``window`` segments) and, given n, the verdict."""
    from artforms_ros.studies.criteria import judge, windowed_markdown, windowed_table

    lines = [f"Windowed stability table (per {window} segments; criteria: docs/robustness.md)", ""]
    lines += windowed_markdown(windowed_table(rows, window))
    if n:
        v = judge(rows, n)
        lines += ["", f"converged: {v.converged} (after {v.segments_to_converge} segments), stable: {v.stable}"
                  + (f"; {v.reason}" if v.reason else "")]
    return lines


def _cmd_config(a: argparse.Namespace) -> int:
    from artforms_ros.core.arm_config import arm_configuration, write_arm_config

    values = arm_configuration(a.links, a.min_deg, a.max_deg, a.home_deg, offsets_deg=a.offsets_deg,
                               directions=a.directions)
    out = Path(a.out)
    if out.exists() and not a.force:
        raise ArtformsError(f"{out} exists; give another --out or --force to replace it")
    for path in write_arm_config(out, values, targets=a.targets, seed=a.seed, joint_names=a.joint_names):
        print(f"wrote {path}")
    print(f"next: artforms experiment --config {out} --segments 3000 --out runs/{out.stem}")
    return 0


def _cmd_stability(a: argparse.Namespace) -> int:
    from artforms_ros.core.metrics import read_metrics

    path = Path(a.run)
    csv_path = path / "metrics.csv" if path.is_dir() else path
    if not csv_path.is_file():
        raise ArtformsError(f"{csv_path} does not exist; give a run directory holding metrics.csv or the CSV itself")
    rows = read_metrics(csv_path)
    if not rows:
        raise ArtformsError(f"{csv_path} holds no segments")
    print("\n".join(stability_lines(rows, a.joints, a.window)))
    return 0


def _cmd_bench(a: argparse.Namespace) -> int:
    from artforms_ros.studies.bench import run_bench

    if a.profile:
        from artforms_ros.studies.bench import profile_hierarchy

        summary = profile_hierarchy(a.profile, plant=a.plant, record=not a.no_recorder)
        print(json.dumps(summary, indent=2, sort_keys=True) if a.json else
              "\n".join(f"{k}  {v:.3f}" if isinstance(v, float) else f"{k}  {v}" for k, v in summary.items()))
        print(f"wrote {a.profile}/profile.md and one .pstats (and .txt) per node process", file=sys.stderr)
        return 0
    if a.no_dds and a.dds_only:
        raise SystemExit("artforms bench: --no-dds and --dds-only exclude each other")
    res = run_bench(quick=a.quick, hierarchy=not a.no_dds, repeats=a.repeats, in_process=not a.dds_only,
                    progress=lambda m: print(f"[bench] {m}", file=sys.stderr, flush=True))
    if a.json:
        print(json.dumps(res, indent=2, sort_keys=True))
    else:
        width = max(len(k) for k in res)
        for k, v in res.items():
            print(f"{k:<{width}}  {v:.3f}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    return 0


def _cmd_params(a: argparse.Namespace) -> int:
    from itertools import chain

    from artforms_ros.core.config import describe_parameters, parameters_markdown
    from artforms_ros.ros.ros_params import describe_node_parameters, node_parameters_markdown

    lines = (chain(parameters_markdown(), [""], node_parameters_markdown()) if a.markdown
             else chain(describe_parameters(), describe_node_parameters()))
    for line in lines:
        print(line)
    return 0


def _cmd_reproduce(a: argparse.Namespace) -> int:
    from artforms_ros.studies.reproduce import reproduce

    report = reproduce(Path(a.out), quick=a.quick, only=a.only)
    print(report.read_text())
    return 0


def _cmd_lines(a: argparse.Namespace) -> int:
    from dataclasses import asdict

    from artforms_ros.core.config import load_config
    from artforms_ros.core.paths import config_file
    from artforms_ros.studies.lines import START_POSTURES, line_reports, report_table, write_line_reports

    path = config_file(a.config)
    cfg = load_config(path)
    starts = a.starts or START_POSTURES
    reports = line_reports(cfg, starts=starts)
    out = Path(a.out) if a.out else Path("runs") / f"lines_{Path(path).stem}"
    files = write_line_reports(reports, out, cfg)
    if a.json:
        print(json.dumps([asdict(r) for r in reports], indent=2, default=str))
    else:
        print(f"{cfg.n}-joint arm, {path}: {len(reports)} lines, points {cfg['step_length']:g} lu apart")
        print("\n".join(report_table(reports, cfg.n, starts)))
        print(f"wrote {', '.join(str(f) for f in files)}")
    return 0


def _cmd_compare(a: argparse.Namespace) -> int:
    import numpy as np

    from artforms_ros.studies.baseline import run_dls_experiment, start_posture_deg
    from artforms_ros.core.config import load_config
    from artforms_ros.studies.experiment import run_experiment
    from artforms_ros.core.paths import config_file

    base = load_config(config_file(a.config))
    segs = a.segments or base["max_passes"]
    last = min(a.window, segs)
    keys = ("completed", "steps", "hand_effort", "postural_error", "joint_effort", "step_size", "heuristic_density")
    ratchet = base["ratchet"] if a.ratchet == "config" else a.ratchet == "on"
    for start in a.start:
        cfg = load_config(config_file(a.config), {"home_posture_deg": start_posture_deg(base, start)})
        art = run_experiment(cfg, segments=segs, progress=False, plots=False).rows
        dls = run_dls_experiment(cfg, segs, mu=a.mu, null_gain=a.null_gain, limit_gain=a.limit_gain, ratchet=ratchet)
        gain = cfg["lambda"] / cfg["joint_scale"] if a.null_gain is None else a.null_gain
        print(f"{cfg.n}-joint arm, {start} start {[round(v, 1) for v in cfg['home_posture_deg']]}, {segs} segments; "
              f"DLS: mu {a.mu}, null-space gain {gain:g}, joint-limit gain {a.limit_gain:g}, ratchet {ratchet}")
        print(f"reached, fraction of all {segs} segments: ARTFORMS {np.mean([r.completed for r in art]):.4f}, "
              f"DLS {np.mean([r.completed for r in dls]):.4f}; means over the last {last}:")
        print(f"{'metric':<20}{'ARTFORMS (learned, no model)':>30}{'DLS (analytic Jacobian)':>26}")
        for k in keys:
            va = float(np.mean([getattr(r, k) for r in art[-last:]]))
            vd = float(np.mean([getattr(r, k) for r in dls[-last:]]))
            print(f"{k:<20}{va:>30.4f}{vd:>26.4f}")
        print()
    return 0


def parse_settings(items: Sequence[str] | None) -> dict:
    """``KEY=VALUE`` pairs (the value read as YAML: 1, 0.5, true, [1, 2]) as configuration overrides."""
    import yaml

    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ArtformsError(f"--set takes KEY=VALUE (a configuration key, `artforms params`), got {item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def names_list(text: str | None) -> list[str] | None:
    """``--joint-names a,b,c`` -> ['a', 'b', 'c'] (blanks dropped); None when not given."""
    return [n.strip() for n in text.split(",") if n.strip()] if text else None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _add_experiment(sub) -> None:
    """`artforms experiment`."""
    e = sub.add_parser("experiment", help="in-process run on a kinematic plant; writes CSV, JSON, PNG")
    e.add_argument("--config", default="seed_3joint_chained.yaml", help="YAML file or shipped config name")
    e.add_argument("--segments", type=positive_int, default=None, help="path segments (default: max_passes)")
    e.add_argument("--out", default="runs/experiment", help="output directory")
    e.add_argument("--seed", type=int, default=None, help="the run's one random seed (overrides the config): "
                   "heuristics, critic noise, wander and the CMAC hash tables (unless cmac_seed is set)")
    e.add_argument("--cmac-seed", type=int, default=None, help="seed of the CMAC hash tables alone (overrides "
                   "the one derived from --seed)")
    e.add_argument("--window", type=positive_int, default=500, help="segments per row of the stability table")
    e.add_argument("--resume", action="store_true", help="continue the run in --out: its memory loaded, its "
                   "metrics.csv appended to (an --out that holds a run is otherwise refused)")
    e.add_argument("--force", action="store_true", help="replace the run in --out")
    e.add_argument("--json", action="store_true", help="print the whole summary (summary.json) instead of the "
                   "short table and the stability table")
    e.add_argument("--quiet", action="store_true", help="no progress, no tables: only where the files went")
    e.set_defaults(fn=_cmd_experiment)


def _add_view(sub) -> None:
    """`artforms view`."""
    v = sub.add_parser("view", help="an animation (GIF) of the arm from a bag or a run: postures, the hand path "
                       "against the straight line, targets, obstacles, and the learning curves beside it")
    v.add_argument("bag", metavar="RUN_OR_BAG", help="rosbag2 directory (MCAP or sqlite3) or .mcap file of the "
                   "contract's topics, or an artforms run output directory (its bag, configuration and metrics.csv)")
    v.add_argument("--config", default=None, help="the arm's configuration (links, joint mapping; default: the "
                   "run's, or seed_3joint_chained.yaml for a bag)")
    v.add_argument("--out", default="view.gif", help="the animation to write: a .gif, or an .mp4 (H.264)")
    v.add_argument("--metrics", default=None, help="a run's metrics.csv: its learning curves beside the arm "
                   "(default: the run directory's)")
    v.add_argument("--frames", type=positive_int, default=200, help="frames, spread over the recorded motion")
    v.add_argument("--fps", type=positive_int, default=20, help="frames per second of the GIF")
    v.add_argument("--namespace", default=None, help="the arm's namespace in a bag holding several")
    v.add_argument("--joint-names", default=None, help="the bag's joint names, base to hand (default joint_1..n)")
    v.add_argument("--joint-states-topic", default=None, help="sensor_msgs/JointState topic (default: the run's, "
                   "or joint_states)")
    v.add_argument("--segments", default=None, metavar="FIRST:LAST", help="only these segments (from 0), e.g. "
                   "0:40 for the first passes")
    v.add_argument("--title", default="", help="title of the arm panel")
    v.set_defaults(fn=_cmd_view)


def _add_sweep(sub) -> None:
    """`artforms sweep`."""
    sw = sub.add_parser("sweep", help="a grid over configuration parameters (the seed's section 4.8 study), one "
                        "run per cell and seed on a Dask cluster; resumable results.csv and heat maps")
    sw.add_argument("--config", default="seed_3joint_chained.yaml", help="the base configuration (YAML file or "
                    "shipped name)")
    sw.add_argument("--grid", action="append", required=True, metavar="KEY=v1,v2",
                    help="a configuration key and its values (repeatable): --grid general=32,64 "
                    "--grid quantization_hand=0.02,0.04")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE", help="a configuration key over every cell "
                    "(repeatable), e.g. --set hashing=unh: the grid over a variant of the base configuration")
    sw.add_argument("--seeds", type=int, nargs="+", default=[0], help="run seeds of every cell (default 0)")
    sw.add_argument("--segments", type=positive_int, default=1000, help="path segments per run")
    sw.add_argument("--out", default="runs/sweep", help="output directory (finished cells are not rerun)")
    sw.add_argument("--workers", type=positive_int, default=None, help="worker processes of the embedded Dask "
                    "cluster (default: CPU cores)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler "
                    "(tcp://host:8786) instead of the embedded cluster")
    sw.set_defaults(fn=_cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="artforms", description="ARTFORMS-2 CMAC trajectory planner (Rudolph 1992)")
    p.add_argument("-v", "--verbose", action="store_true")
    sub = p.add_subparsers(dest="cmd", required=True)

    _add_experiment(sub)
    _add_sweep(sub)
    _add_view(sub)

    rb = sub.add_parser("robustness", help="a generated suite of untuned arms and tasks: fraction converged and "
                        "stable (docs/robustness.md)")
    rb.add_argument("--family", choices=("curvate", "user"), default="curvate",
                    help="curvate: arms and tasks along whose lines the curvate posture can be held; user: arms and "
                    "tasks as a user brings them, the posture judged against what each line allows "
                    "(docs/robustness.md)")
    rb.add_argument("--out", default=None, help="output directory (finished runs are not rerun; default "
                    "runs/robustness, runs/robustness_user for the user family)")
    rb.add_argument("--seed", type=int, default=0, help="seed of the generated suite")
    rb.add_argument("--segments", type=positive_int, default=3000, help="path segments per run")
    rb.add_argument("--joints", type=positive_int, nargs="+", default=None, help="joint counts (default: 3 4 5 6 7 "
                    "9 12 20; user family 3 4 5 6 8 10 14)")
    rb.add_argument("--arms-per-n", type=positive_int, default=None, help="generated arms per joint count "
                    "(default 3; user family 7)")
    rb.add_argument("--seeds-per-arm", type=positive_int, default=2, help="run seeds per arm and task")
    rb.add_argument("--workers", type=positive_int, default=None, help="worker processes of the embedded Dask "
                    "cluster (default: CPU cores)")
    rb.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler "
                    "(tcp://host:8786; `dask scheduler`, then `dask worker ADDRESS` on each machine) instead of the "
                    "embedded cluster; its workers write the cells into --out, so they must see that directory")
    rb.add_argument("--set", action="append", metavar="KEY=VALUE", help="a configuration key over every run "
                    "(repeatable), e.g. --set postural_projection=nullspace: a variant on the same arms and tasks")
    rb.set_defaults(fn=_cmd_robustness)

    cf = sub.add_parser("config", help="write a complete, commented configuration for your own arm (the general "
                        "rule for its joint count), and on request a target file and a ROS parameter file")
    cf.add_argument("--links", type=float, nargs="+", required=True, help="link lengths, base to hand (lu)")
    cf.add_argument("--min-deg", type=float, nargs="+", default=None, help="lower joint stops, planner degrees "
                    "(180 = straight; default 10 each)")
    cf.add_argument("--max-deg", type=float, nargs="+", default=None, help="upper joint stops (default 210 each)")
    cf.add_argument("--home-deg", type=float, nargs="+", default=None, help="home posture (default: base 90, the "
                    "others bent equally, clipped into the stops)")
    cf.add_argument("--offsets-deg", type=float, nargs="+", default=None, help="joint_offsets_deg: the planner "
                    "angle of each robot joint at its zero (0 180 180 ... for a robot whose zero is straight)")
    cf.add_argument("--directions", type=float, nargs="+", default=None, help="joint_directions: +1 or -1 per joint")
    cf.add_argument("--joint-names", nargs="+", default=None, help="the robot's joint names, base first: also "
                    "write <stem>_ros_params.yaml for the nodes")
    cf.add_argument("--targets", type=int, default=0, help="also write <stem>.tgt with this many chained targets "
                    "whose lines stay reachable within the stops")
    cf.add_argument("--seed", type=int, default=0, help="seed of the target draw")
    cf.add_argument("--out", default="my_arm.yaml", help="the configuration file to write")
    cf.add_argument("--force", action="store_true", help="replace an existing file")
    cf.set_defaults(fn=_cmd_config)

    ln = sub.add_parser("lines", help="what the arm's stops allow along each line of its task, before anything "
                        "is learned: reachable, followed by one route of postures, the least postural error on it; "
                        "writes lines.csv, lines.json and lines.png")
    ln.add_argument("--config", default="seed_3joint_chained.yaml", help="YAML file or shipped config name")
    ln.add_argument("--starts", type=positive_int, default=None, help="start postures tried per line (default 16, "
                    "as the robustness suites)")
    ln.add_argument("--out", default=None, help="directory for lines.csv / .json / .png (default: runs/lines_<config>)")
    ln.add_argument("--json", action="store_true", help="print the reports as JSON instead of the table")
    ln.set_defaults(fn=_cmd_lines)

    st = sub.add_parser("stability", help="windowed stability table of a run (metrics.csv), and the verdict")
    st.add_argument("run", help="run directory (holding metrics.csv) or a metrics.csv")
    st.add_argument("--window", type=positive_int, default=500, help="segments per table row")
    st.add_argument("--joints", type=positive_int, default=None, help="joints of the arm: also judge converged/stable")
    st.set_defaults(fn=_cmd_stability)

    b = sub.add_parser("bench", help="speed figures measured on this machine")
    b.add_argument("--json", action="store_true")
    b.add_argument("--quick", action="store_true", help="shorter training before timing")
    b.add_argument("--no-dds", action="store_true", help="skip the hierarchy-over-DDS measurement")
    b.add_argument("--dds-only", action="store_true", help="only the hierarchy over DDS (and its ping-pong)")
    b.add_argument("--repeats", type=positive_int, default=None,
                   help="rounds of the DDS figures (each round: a ping-pong, then the four cases; default 3, "
                        "--quick 1); the figures are medians over the rounds")
    b.add_argument("--profile", metavar="DIR", default=None,
                   help="instead: one hierarchy run with every node process under cProfile; writes DIR/profile.md "
                        "(where each process spends its time per planning step) and the .pstats files")
    b.add_argument("--plant", choices=("dynamic", "kinematic"), default="dynamic", help="the arm of --profile")
    b.add_argument("--no-recorder", action="store_true", help="--profile without the bag recorder")
    b.set_defaults(fn=_cmd_bench)

    pa = sub.add_parser("params", help="document every configuration parameter")
    pa.add_argument("--markdown", action="store_true", help="as a Markdown table (docs/parameters.md)")
    pa.set_defaults(fn=_cmd_params)

    r = sub.add_parser("reproduce", help="run the seed reproductions and write report.md with plots")
    r.add_argument("--out", default="runs/reproduce")
    r.add_argument("--quick", action="store_true", help="fewer segments (a smoke run, not the figures)")
    r.add_argument("--only", default=None, metavar="SECTION",
                   help="run one section alone (reproduce.ONLY_SECTIONS): artforms1 = ARTFORMS-1 vs ARTFORMS-2 "
                        "(docs/artforms1.md), adaptive_critic = the adaptive vs the analytic critic "
                        "(docs/adaptive_critic.md), training_modes = endpoint control and the retraining rules "
                        "(docs/learning.md)")
    r.set_defaults(fn=_cmd_reproduce)

    c = sub.add_parser("compare", help="the planner against damped-least-squares IK on the same targets and metrics")
    c.add_argument("--config", default="seed_3joint_chained.yaml")
    c.add_argument("--segments", type=positive_int, default=None)
    c.add_argument("--window", type=int, default=100, help="segments averaged at the end")
    c.add_argument("--mu", type=float, default=0.5, help="DLS damping")
    c.add_argument("--null-gain", type=float, default=None, help="DLS null-space gain on the postural step of eq. 4.7 "
                   "(default: the planner's lambda / joint_scale)")
    c.add_argument("--limit-gain", type=float, default=0.02, help="DLS joint-limit-avoidance gain (rad per step at a "
                   "stop, in the null space)")
    c.add_argument("--ratchet", choices=("config", "on", "off"), default="config", help="DLS ratchet (default: as the "
                   "configuration)")
    c.add_argument("--start", nargs="+", choices=("config", "curvate", "folded"), default=["config"],
                   help="start postures to compare from (both methods start there)")
    c.set_defaults(fn=_cmd_compare)

    sub.add_parser("servo-bench", help="SERVO tracking benchmark (PD vs PD + CMAC) and 9-joint sim speed; "
                   "options: `artforms servo-bench --help`")

    from artforms_ros.bags.cli import register as register_bag
    from artforms_ros.cli.ros_cli import register as register_ros  # imports rclpy only when such a command runs
    from artforms_ros.cli.ros_tools import register as register_tools

    register_bag(sub)
    register_ros(sub)
    register_tools(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["servo-bench"]:  # its own option parser (servo_sim.tracking_bench)
        from servo_sim.tracking_bench import main as tracking_main

        return tracking_main(argv[1:])
    parser = build_parser()
    a = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if a.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(a.fn(a) or 0)
    except ArtformsError as e:
        print(f"artforms {a.cmd}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"artforms {a.cmd}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
