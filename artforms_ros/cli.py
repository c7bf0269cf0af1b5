"""The `artforms` command.

    artforms experiment --config FILE [--segments N] [--out DIR] [--seed S]
    artforms bench [--json] [--quick]
    artforms params
    artforms reproduce [--out DIR] [--quick]
    artforms compare [--config FILE] [--segments N]
    artforms servo-bench [--out DIR] [--joints 3 6] ...
    artforms run ...          (the ROS hierarchy; see `artforms run --help`)
    artforms playback BAG --out OUT.npz [--memory IN.npz] [--config FILE]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Sequence

from .errors import ArtformsError

log = logging.getLogger("artforms")


def _cmd_experiment(a: argparse.Namespace) -> int:
    from .config import load_config
    from .experiment import run_experiment
    from .paths import config_file

    overrides = {}
    if a.seed is not None:
        overrides["seed"] = a.seed
    cfg = load_config(config_file(a.config), overrides)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    res = run_experiment(cfg, segments=a.segments, out_dir=out, progress=not a.quiet)
    print(json.dumps(res.summary, indent=2, sort_keys=True))
    print(f"wrote {out / 'metrics.csv'}, {out / 'summary.json'}, {out / 'memory.npz'} and PNG plots to {out}")
    return 0


def _cmd_bench(a: argparse.Namespace) -> int:
    from .bench import run_bench

    res = run_bench(quick=a.quick, hierarchy=not a.no_dds)
    if a.json:
        print(json.dumps(res, indent=2, sort_keys=True))
    else:
        width = max(len(k) for k in res)
        for k, v in res.items():
            print(f"{k:<{width}}  {v:.3f}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    return 0


def _cmd_params(a: argparse.Namespace) -> int:
    from .config import describe_parameters, parameters_markdown

    for line in (parameters_markdown() if a.markdown else describe_parameters()):
        print(line)
    return 0


def _cmd_reproduce(a: argparse.Namespace) -> int:
    from .reproduce import reproduce

    report = reproduce(Path(a.out), quick=a.quick)
    print(report.read_text())
    return 0


def _cmd_compare(a: argparse.Namespace) -> int:
    import numpy as np

    from .baseline import run_dls_experiment
    from .config import load_config
    from .experiment import run_experiment
    from .paths import config_file

    cfg = load_config(config_file(a.config))
    segs = a.segments or cfg["max_passes"]
    art = run_experiment(cfg, segments=segs, progress=False, plots=False).rows
    dls = run_dls_experiment(cfg, segs, mu=a.mu)
    last = min(a.window, segs)
    keys = ("completed", "steps", "hand_effort", "postural_error", "joint_effort", "step_size", "heuristic_density")
    print(f"{cfg.n}-joint arm, {segs} segments, means over the last {last}:")
    print(f"{'metric':<20}{'ARTFORMS (learned, no model)':>30}{'DLS (analytic Jacobian)':>26}")
    for k in keys:
        va = float(np.mean([getattr(r, k) for r in art[-last:]]))
        vd = float(np.mean([getattr(r, k) for r in dls[-last:]]))
        print(f"{k:<20}{va:>30.4f}{vd:>26.4f}")
    return 0


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="artforms", description="ARTFORMS-2 CMAC trajectory planner (Rudolph 1992)")
    p.add_argument("-v", "--verbose", action="store_true")
    sub = p.add_subparsers(dest="cmd", required=True)

    e = sub.add_parser("experiment", help="in-process run on a kinematic plant; writes CSV, JSON, PNG")
    e.add_argument("--config", default="seed_3joint_chained.yaml", help="YAML file or shipped config name")
    e.add_argument("--segments", type=positive_int, default=None, help="path segments (default: max_passes)")
    e.add_argument("--out", default="runs/experiment", help="output directory")
    e.add_argument("--seed", type=int, default=None, help="random seed (overrides the config)")
    e.add_argument("--quiet", action="store_true", help="no progress output")
    e.set_defaults(fn=_cmd_experiment)

    b = sub.add_parser("bench", help="speed figures measured on this machine")
    b.add_argument("--json", action="store_true")
    b.add_argument("--quick", action="store_true", help="shorter training before timing")
    b.add_argument("--no-dds", action="store_true", help="skip the hierarchy-over-DDS measurement")
    b.set_defaults(fn=_cmd_bench)

    pa = sub.add_parser("params", help="document every configuration parameter")
    pa.add_argument("--markdown", action="store_true", help="as a Markdown table (docs/parameters.md)")
    pa.set_defaults(fn=_cmd_params)

    r = sub.add_parser("reproduce", help="run the seed reproductions and write report.md with plots")
    r.add_argument("--out", default="runs/reproduce")
    r.add_argument("--quick", action="store_true", help="fewer segments (a smoke run, not the figures)")
    r.set_defaults(fn=_cmd_reproduce)

    c = sub.add_parser("compare", help="the planner against damped-least-squares IK on the same targets and metrics")
    c.add_argument("--config", default="seed_3joint_chained.yaml")
    c.add_argument("--segments", type=positive_int, default=None)
    c.add_argument("--window", type=int, default=100, help="segments averaged at the end")
    c.add_argument("--mu", type=float, default=0.5, help="DLS damping")
    c.set_defaults(fn=_cmd_compare)

    sub.add_parser("servo-bench", help="SERVO tracking benchmark (PD vs PD + CMAC) and 9-joint sim speed; "
                   "options: `artforms servo-bench --help`")

    for extra in ("ros_cli",):  # optional subcommands that need rclpy or other extras
        try:
            mod = __import__(f"artforms_ros.{extra}", fromlist=["register"])
            mod.register(sub)
        except ImportError as err:  # pragma: no cover - depends on the install
            log.debug("subcommands of %s unavailable: %s", extra, err)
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
