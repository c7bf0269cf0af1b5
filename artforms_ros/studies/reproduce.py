"""`artforms reproduce`: the seed's ARTISTS results, regenerated on this machine.

Runs the experiments behind Figs. 4.2-4.5 (postural drift and memory use), Appendix C
(generalization slew rate vs C and q_h), Figs. 4.21/4.22 (9-joint uncurling), Tables 4.1 and 5.1,
section 4.8 (the gross parameterization P1-P4, P_u, P_o and the memory-size series, through
`artforms sweep` on Dask), section 4.8.12 (critic noise), section 5.5 (obstacles), ARTFORMS-1 against ARTFORMS-2 (sections
3.3-3.4, 4.2-4.4, 5.1; studies/artforms1.py), long runs of the shipped configurations and
the generated robustness suite, and writes
``report.md`` with the measured figures next to each run's metrics.csv / summary.json / PNGs.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from artforms_ros.core.config import SEED_RULES, load_config
from artforms_ros.core.errors import ConfigError
from artforms_ros.studies.experiment import ExperimentResult, run_experiment
from artforms_ros.core.paths import config_file
from artforms_ros.studies.plots import plot_curves

SEED_MEMORY = {"fig4_2_sequential_unconstrained": 756, "fig4_3_chained_unconstrained": 2039,
               "fig4_3_chained_unconstrained_no_home_after_failure": 2039,
               "fig4_4_chained_constrained": 1215, "fig4_5_sequential_constrained": 739}


def _run(name: str, cfg_name: str, out: Path, segments: int, overrides: dict | None = None) -> ExperimentResult:
    cfg = load_config(config_file(cfg_name), overrides or {})
    print(f"[reproduce] {name}: {cfg_name} {overrides or ''} x {segments} segments", flush=True)
    return run_experiment(cfg, segments=segments, out_dir=out / name, progress=False)


def _heur_after(res: ExperimentResult, first: int) -> int:
    return int(sum(r.heuristic_steps for r in res.rows[first:]))


def pass_consistency(res: ExperimentResult, n_targets: int) -> tuple[list[float], list[float]]:
    """(max, mean) absolute joint change (deg) of the postures at the targets from one pass to
    the next, per pass."""
    post = np.degrees(np.array(res.end_postures))
    mx, mean = [], []
    for p in range(1, len(post) // n_targets):
        d = np.abs(post[p * n_targets:(p + 1) * n_targets] - post[(p - 1) * n_targets:p * n_targets])
        mx.append(float(d.max()))
        mean.append(float(d.mean()))
    return mx, mean


def _settled(series: list[float], limit: float) -> int | None:
    """First pass (1-based) from which every later value stays below ``limit``."""
    return next((i + 1 for i in range(len(series)) if all(c < limit for c in series[i:])), None)


SEED_TABLE_4_1 = {3: "1501 -> 973..1076 (28-35%)", 4: "1400 -> 908..1149 (18-35%)", 6: "2840 -> 1371..2698 (5-50%)"}


def table_4_1(out: Path, segments: int, resume: int = 40) -> list[str]:
    """Seed §4.8.10.1: converge a chained run, record passes of its motion to a bag, play the bag
    into an EMPTY memory (`train_from_bag`, the same code as `artforms playback`), resume normal
    training for ``resume`` segments (5 passes), and compare memory use."""
    import shutil

    from artforms_ros.core.cmac import CMAC
    from artforms_ros.studies.experiment import record_passes
    from artforms_ros.studies.playback import train_from_bag

    lines = ["## Table 4.1: memory use reduced by playback training", "",
             f"Each arm trains {segments} chained segments; then 1 or 2 converged passes are recorded to a bag "
             "(joint_states + hand_position), the bag is played into an empty memory, and normal training resumes "
             f"for {resume} segments. Reduction = 1 - U(after) / U(original).", "",
             "| arm | original U | recorded passes | U after playback | U after resuming | reduction | "
             "heuristic steps while resuming | completed | seed |", "|---|---|---|---|---|---|---|---|---|"]
    # the 3-joint arm also under the seed's rules: the defaults' original memory is leaner (docs/reproduction.md)
    arms = ((3, "seed_3joint_chained.yaml", {}, ""), (3, "seed_3joint_chained.yaml", SEED_RULES, ", the seed's rules"),
            (4, "seed_4joint_chained.yaml", {}, ""), (6, "seed_6joint_chained.yaml", {}, ""))
    for n, name, overrides, label in arms:
        cfg = load_config(config_file(name), overrides)
        print(f"[reproduce] table 4.1: {n} joints{label}", flush=True)
        base = run_experiment(cfg, segments=segments, progress=False, plots=False)
        u0 = base.planner.ltm.memory_vectors()
        for passes in (1, 2):
            theta = base.end_postures[-1].copy()
            tag = f"{n}joint{'_seed_rules' if overrides else ''}_{passes}pass"
            bag = out / "table4_1" / f"{tag}_bag"
            shutil.rmtree(bag, ignore_errors=True)
            bag.parent.mkdir(parents=True, exist_ok=True)
            record_passes(base.planner, theta, cfg["targets"], bag, passes=passes,
                          start_index=segments % len(cfg["targets"]), train=False)
            # the report regenerates its own files: a rerun into the same --out replaces them
            pb = train_from_bag(bag, cfg, out=bag.parent / f"{tag}_playback.npz", overwrite=True)
            mem = CMAC(pb.planner.ltm.config)
            mem.weights[:], mem.counts[:] = pb.planner.ltm.weights, pb.planner.ltm.counts
            r2 = run_experiment(cfg, segments=resume, ltm=mem, progress=False, plots=False)
            u1 = mem.memory_vectors()
            lines.append(f"| {n} joints{label}, M {cfg['memsize']} | {u0} | {passes} | {pb.memory_vectors_after} | {u1} | "
                         f"{100 * (1 - u1 / u0):.0f}% | {sum(r.heuristic_steps for r in r2.rows)} | "
                         f"{r2.summary['completed_segments']}/{resume} | {SEED_TABLE_4_1[n]} |")
    lines += ["", "Bags and playback memories: `table4_1/`.", ""]
    return lines


# Seed Table 5.1 (section 5.2.1): K vector per phase (the seed lists the base joint too; K here has
# the n - 1 non-base entries, so the seed's [1.0, 1.0, 1.2] is [1.0, 1.2]) and the memory vectors.
SEED_TABLE_5_1 = {
    3: ("seed_3joint_chained.yaml", [([1.0, 1.0], 1389), ([1.0, 1.2], 1494), ([1.0, 1.0], 1500), ([1.2, 1.0], 1608),
                                     ([1.0, 1.0], 1609)]),
    4: ("seed_4joint_chained.yaml", [([1.0, 1.0, 1.0], 1072), ([1.0, 1.5, 1.0], 1735), ([1.0, 1.0, 1.0], 1755),
                                     ([1.5, 1.0, 1.0], 2415), ([1.0, 1.0, 1.0], 2423)]),
}


def table_5_1(out: Path, phase: int) -> list[str]:
    """Seed §5.2.1: change K, restore it, change it another way, restore it (``kv_schedule``), and
    read the memory vectors at the end of every phase of ``phase`` segments. The seed's claim:
    restoring a K vector visits no new state space (memory use is conserved), and the arm resumes
    the old posture within about one path segment."""
    lines = ["## Table 5.1: restoring K conserves memory (section 5.2.1)", "",
             f"Chained runs with `kv_schedule`: five phases of {phase} segments each, K changed at every phase "
             "boundary; memory vectors U at the end of each phase. 'U added' is the growth during the phase; "
             "'resumed in' counts the segments after the change until the postural error density (measured "
             "against the K in force) is back below twice its mean over the last 50 segments of the previous "
             "phase with the same K.", "",
             "| arm | phase | K (non-base joints) | U at phase end | U added | postural error (last 50) | "
             "resumed in (segments) | heuristic steps | seed K | seed U |", "|---|---|---|---|---|---|---|---|---|---|"]
    for n, (name, phases) in SEED_TABLE_5_1.items():
        sched = [[k * phase] + kv for k, (kv, _) in enumerate(phases)]
        print(f"[reproduce] table 5.1: {n} joints, {len(phases)} phases x {phase}", flush=True)
        r = _run(f"table5_1_{n}joint", name, out, phase * len(phases), {"kv_schedule": sched})
        u_prev = 0
        settled: dict[tuple, float] = {}
        for k, (kv, seed_u) in enumerate(phases):
            w = r.rows[k * phase:(k + 1) * phase]
            u = w[-1].memory_vectors
            pe = float(np.mean([m.postural_error for m in w[-50:]]))
            ref = settled.get(tuple(kv))
            resumed = "" if ref is None else next((str(i) for i, m in enumerate(w) if m.postural_error <= 2 * ref),
                                                  f"> {phase}")
            settled.setdefault(tuple(kv), pe)
            seed_k = "[1.0, " + ", ".join(f"{x:.1f}" for x in kv) + "]"
            lines.append(f"| {n} joints | {k + 1} | {kv} | {u} | {u - u_prev} | {pe:.2f} | {resumed} | "
                         f"{sum(m.heuristic_steps for m in w)} | {seed_k} | {seed_u} |")
            u_prev = u
    lines += ["", "The seed does not state its phase lengths; the comparison is of the pattern (growth when K "
              "moves to a new posture, little or none when it returns to one already learned).", ""]
    return lines


NOISE_LEVELS = (0.0, 0.01, 0.05, 0.07, 0.10, 0.15, 0.20, 0.30)


def critic_noise(out: Path, segments: int) -> list[str]:
    """Seed §4.8.12: zero-mean uniform noise of variance sigma^2 = noise * (cos(phi_0) -
    cos(phi_90)) on the dot product both critics judge (the seed: 1-20 %; learning "little
    affected" below 20 %, heuristic help "throughout" at 20 %)."""
    lines = ["## Section 4.8.12: inaccurate critics (3 joints chained, P4)", "",
             f"{segments} segments per noise level; noise = the variance sigma^2 of the uniform noise on the "
             "critics' dot product as a fraction of cos(phi_0) - cos(phi_90) (ARM.INI's `noise`), the noisy "
             "cosine clipped to [-1, 1]. Heuristic density over the last 100 segments = heuristic steps / steps.",
             "", "| noise (sigma^2) | completed | heuristic steps (last 100) | heuristic density (last 100) | "
             "postural error (last 100) | memory vectors |", "|---|---|---|---|---|---|"]
    for nz in NOISE_LEVELS:
        r = _run(f"sec4_8_12_noise{nz:g}", "seed_3joint_chained.yaml", out, segments, {"noise": nz})
        last = r.rows[-100:]
        h = sum(m.heuristic_steps for m in last)
        lines.append(f"| {nz:.0%} | {r.summary['completed_segments']}/{segments} | {h} | "
                     f"{h / max(1, sum(m.steps for m in last)):.4f} | {r.summary['postural_error_last_100']:.2f} | "
                     f"{r.summary['memory_vectors']} |")
    lines += ["", "Seed: performance little affected up to 15 %; at 20 % the system asked for heuristic help "
              "throughout.", ""]
    return lines


LONG_RUNS = ("seed_3joint_chained.yaml", "seed_4joint_chained.yaml", "seed_6joint_chained.yaml",
             "seed_9joint_uncurl.yaml")


def long_runs(out: Path, segments: int, window: int) -> list[str]:
    """The shipped configurations far past the seed's 1000 segments: windowed table and the
    converged / stable verdict (docs/robustness.md) of each."""
    from artforms_ros.studies.criteria import judge, windowed_markdown, windowed_table

    lines = [f"## Long runs: the shipped configurations for {segments} segments", "",
             f"Means per {window} segments (heuristic steps summed); verdicts by the criteria of "
             "docs/robustness.md.", ""]
    for name in LONG_RUNS:
        r = _run("long_" + name.removesuffix(".yaml"), name, out, segments)
        v = judge(r.rows, r.planner.cfg.n)
        lines += [f"### {name}: converged {'yes, after ' + str(v.segments_to_converge) + ' segments' if v.converged else 'no'}"
                  f", stable {'yes' if v.stable else 'no'}{' (' + v.reason + ')' if v.reason else ''}", ""]
        lines += windowed_markdown(windowed_table(r.rows, window)) + [""]
    return lines


def scale_50(out: Path, segments: int, window: int) -> list[str]:
    """The 50-joint arm (config/arm_50joint_chained.yaml): windowed table and the converged /
    stable verdict (the seed stops at 20 joints)."""
    from artforms_ros.studies.criteria import judge, windowed_markdown, windowed_table

    name = "arm_50joint_chained.yaml"
    r = _run("scale_50joint", name, out, segments)
    v = judge(r.rows, r.planner.cfg.n)
    lines = [f"## Scale: 50 joints ({name}, {segments} segments)", "",
             f"Converged {'yes, after ' + str(v.segments_to_converge) + ' segments' if v.converged else 'no'}, "
             f"stable {'yes' if v.stable else 'no'}{' (' + v.reason + ')' if v.reason else ''}; "
             f"{r.summary['completed_segments']}/{r.summary['segments']} completed, memory vectors "
             f"{r.summary['memory_vectors']}. Means per {window} segments (heuristic steps summed):", ""]
    return lines + windowed_markdown(windowed_table(r.rows, window)) + [""]


#: the seed's gross parameterizations P = (C, q_h x 100, q_j x 10, M) (§4.8.5, §4.8.6): C the
#: generalization, q_h the hand direction's quantization, q_j the joints' (deg), M the memory size
SEED_PARAMETERIZATIONS = {"P1": (32, 4, 8), "P2": (32, 8, 8), "P3": (64, 4, 4), "P4": (64, 4, 8)}
SEED_EXTREMES = {"P_u": ((32, 2, 2, 20000), "19817 vectors (99.1 % of M), slew rate > 500 %, worse than table lookup"),
                 "P_o": ((32, 16, 16, 5000), "699 vectors, twice the best hand effort and postural error (mean and "
                                             "variance), the least slew rate of all")}
#: the memory sizes of the seed's §4.8.9 series, P = (32, 4, 8, M)
ANOMALY_SIZES = tuple(range(23990, 24011))


def _p_keys(c: int, qh: int, qj: int) -> dict[str, float]:
    return {"general": c, "quantization_hand": qh / 100.0, "quantization_joint_deg": qj / 10.0}


def _p_of(row: dict) -> tuple[int, int, int]:
    return (int(row["general"]), int(round(float(row["quantization_hand"]) * 100)),
            int(round(float(row["quantization_joint_deg"]) * 10)))


def _sweep_row_text(label: str, p: str, row: dict, seed_says: str) -> str:
    return (f"| {label} | {p} | {row['memory_vectors']} ({100 * float(row['memory_fraction']):.1f} %) | "
            f"{float(row['heuristic_density_last_100']):.4f} | {float(row['postural_error_last_100']):.3f} | "
            f"{float(row['hand_effort_last_100']):.4f} | {float(row['slew_rate_last_100']):.1f} | "
            f"{row['completed_segments']}/{row['segments']} | {seed_says} |")


def parameter_study(out: Path, quick: bool = False, workers: int = 2) -> list[str]:
    """Seed §4.8 through `artforms sweep` (the embedded Dask cluster): the grid that holds the
    seed's winners P1-P4 (C 32/64 x q_h 0.04/0.08 x q_j 0.4/0.8 deg at M 20000), the under- and
    over-generalizing P_u and P_o, and the §4.8.9 series over M = 23990 ... 24010 at P1 with the
    seed's additive hashing beside the default mixed hashing. The 3-joint chained, constrained
    task (`seed_3joint_chained`), additive (`unh`) hashing as the seed's CMAC had, one run seed."""
    from artforms_ros.studies.sweep import run_sweep

    segments = 300 if quick else 1000
    base = "seed_3joint_chained.yaml"
    root = out / "sec4_8"
    print(f"[reproduce] sec4_8: the parameter study on Dask ({workers} workers), {segments} segments per run",
          flush=True)
    grid = run_sweep(root / "grid", {"general": [32, 64], "quantization_hand": [0.04, 0.08],
                                     "quantization_joint_deg": [0.4, 0.8]},
                     config=base, seeds=[0], segments=segments, fixed={"memsize": 20000, "hashing": "unh"},
                     workers=workers)
    by_p = {_p_of(r): r for r in grid["rows"]}
    lines = [f"## Seed §4.8: the gross parameterization, through `artforms sweep` (3 joints chained, constrained, "
             f"additive hashing, {segments} segments, last 100 judged)", "",
             "P = (C, q_h x 100, q_j x 10, M): C the generalization, q_h the hand direction's quantization, q_j the "
             "joints' (deg), M the memory size.", "",
             "| | P | memory vectors U (u) | heuristic density | postural error | hand effort | slew rate % | completed "
             "| the seed |", "|---|---|---|---|---|---|---|---|---|"]
    winners = set(SEED_PARAMETERIZATIONS.values())
    for name, p in SEED_PARAMETERIZATIONS.items():
        lines.append(_sweep_row_text(name, f"({p[0]}, {p[1]}, {p[2]}, 20000)", by_p[p], "one of the four winners"))
    for p in sorted(set(by_p) - winners):
        lines.append(_sweep_row_text("", f"({p[0]}, {p[1]}, {p[2]}, 20000)", by_p[p], "not among the winners"))
    extremes = {}
    for name, ((c, qh, qj, m), says) in SEED_EXTREMES.items():
        r = run_sweep(root / name, {"memsize": [m]}, config=base, seeds=[0], segments=segments,
                      fixed={**_p_keys(c, qh, qj), "hashing": "unh"}, workers=workers)["rows"][0]
        extremes[name] = r
        lines.append(_sweep_row_text(name, f"({c}, {qh}, {qj}, {m})", r, says))
    sizes = ANOMALY_SIZES[8:15] if quick else ANOMALY_SIZES
    series = run_sweep(root / "memsize", {"hashing": ["unh", "mixed"], "memsize": list(sizes)}, config=base,
                       seeds=[0], segments=segments, fixed=_p_keys(32, 4, 8), workers=workers)["rows"]
    lines += ["", f"The results are in `sec4_8/grid/results.csv`, `sec4_8/P_u`, `sec4_8/P_o` "
              f"(`artforms sweep --grid general=32,64 --grid quantization_hand=0.04,0.08 --grid "
              f"quantization_joint_deg=0.4,0.8 --set memsize=20000 --set hashing=unh --segments {segments}` "
              f"gives the grid), heat maps beside them.", "",
              f"### §4.8.9: performance against the memory size, M = {sizes[0]} ... {sizes[-1]} at P1", "",
              "| hashing | postural error min / median / max | its M at the max | hand effort min / median / max "
              "| memory vectors min / max | heuristic steps (last 100), max |", "|---|---|---|---|---|---|"]
    curves = {}
    for h in ("unh", "mixed"):
        rows = sorted((r for r in series if r["hashing"] == h), key=lambda r: int(r["memsize"]))
        pe = np.array([float(r["postural_error_last_100"]) for r in rows])
        he = np.array([float(r["hand_effort_last_100"]) for r in rows])
        u = [int(r["memory_vectors"]) for r in rows]
        worst = int(rows[int(np.argmax(pe))]["memsize"])
        lines.append(f"| {h} | {pe.min():.3f} / {np.median(pe):.3f} / {pe.max():.3f} | {worst} | {he.min():.4f} / "
                     f"{np.median(he):.4f} / {he.max():.4f} | {min(u)} / {max(u)} | "
                     f"{max(int(r['heuristic_steps_last_100']) for r in rows)} |")
        curves[f"postural error ({h})"] = pe.tolist()
        curves[f"hand effort x 100 ({h})"] = (100 * he).tolist()
    plot_curves(list(sizes), curves, root / "memsize" / "memsize_series.png", "memory size M (vectors)",
                "last-100 mean", "P1 = (32, 4, 8, M): performance against M")
    lines += ["", "The seed (§4.8.9, Figs. 4.13/4.14): a low but measurable change of the trajectories with M at a "
              "granularity of one vector, traced to the additive hash's modulus folding the virtual space; M = 24002 "
              "showed a constraint violation on one line. Plot: `sec4_8/memsize/memsize_series.png`.", ""]
    return lines


def robustness_lines(summary: dict, family: str, sub: str) -> list[str]:
    """The report's section on one robustness suite (``summary`` of ``robustness.run_suite``,
    written under ``sub``)."""
    what = ("generated arms" if family == "curvate" else
            "arms and tasks as a user brings them, the posture judged against what each line allows")
    lines = [f"## Robustness suite ({family} family): {summary['runs']} runs on {what}", "",
             f"fraction converged {summary['fraction_converged']:.1%}, converged and stable "
             f"{summary['fraction_stable']:.1%}, median segments to converge "
             f"{summary['median_segments_to_converge']}; per-n fractions:", "",
             "| n | runs | converged | converged and stable |", "|---|---|---|---|"]
    lines += [f"| {n} | {v['runs']} | {v['converged']:.2f} | {v['stable']:.2f} |"
              for n, v in summary["per_n"].items()]
    if family == "user":
        lines += ["", f"With the fixed postural bound: {summary['fraction_stable_fixed_bound']:.1%} converged and "
                  f"stable; with the posture judged against the larger of the floor and the DLS comparator's own "
                  f"postural error on each line: {summary.get('fraction_stable_vs_comparator', float('nan')):.1%}. "
                  f"The DLS comparator completes every segment of its last 300 in "
                  f"{summary['comparator_completes']} runs; of those the planner completes every segment of its "
                  f"last 500 in {summary['all_completed_where_comparator_does']}."]
    lines += ["", f"Per-run table `{sub}/results.csv` and `{sub}/report.md`, plot "
              f"`{sub}/fraction_vs_n.png` (criteria: docs/robustness.md).", ""]
    return lines


#: the sections ``reproduce(only=...)`` runs alone (SECTIONS: name -> its function)
ONLY_SECTIONS = ("artforms1", "adaptive_critic", "training_modes")


def artforms1_lines(out: Path, quick: bool) -> list[str]:
    """The ARTFORMS-1 vs ARTFORMS-2 section (studies/artforms1.py) in ``out/artforms1``."""
    from artforms_ros.studies.artforms1 import artforms1_section

    return artforms1_section(out / "artforms1", 240 if quick else 480)


def adaptive_critic_lines(out: Path, quick: bool) -> list[str]:
    """The adaptive vs analytic critic section (studies/adaptive_critic.py) in ``out/adaptive_critic``."""
    from artforms_ros.studies.adaptive_critic import adaptive_critic_section

    return adaptive_critic_section(out / "adaptive_critic", 200 if quick else 1000)


def training_modes_lines(out: Path, quick: bool) -> list[str]:
    """Endpoint control and the retraining rules (studies/training_modes.py) in ``out/training_modes``."""
    from artforms_ros.studies.training_modes import training_modes_section

    return training_modes_section(out / "training_modes", 150 if quick else 600)


SECTIONS = {"artforms1": artforms1_lines, "adaptive_critic": adaptive_critic_lines,
            "training_modes": training_modes_lines}


def reproduce(out: Path, quick: bool = False, only: str | None = None) -> Path:
    """Run the reproductions into ``out`` and write ``report.md``; ``only`` (one of
    ONLY_SECTIONS) runs that section alone."""
    if only is not None and only not in ONLY_SECTIONS:
        raise ConfigError(f"unknown reproduction section {only!r}; choose one of {list(ONLY_SECTIONS)} "
                          "(or leave out --only for the whole report)")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    S = 200 if quick else 1000
    lines = ["# ARTFORMS-ROS: seed reproduction report", "",
             f"Generated by `artforms reproduce --out {out}{' --quick' if quick else ''}"
             f"{' --only ' + only if only else ''}`; every figure below was measured in this run.", ""]
    if only is not None:
        lines += SECTIONS[only](out, quick) + [f"Total wall time: {time.perf_counter() - t0:.1f} s.", ""]
        report = out / "report.md"
        report.write_text("\n".join(lines))
        return report
    # --- Figs. 4.2 - 4.5 ----------------------------------------------------------------------
    runs = {
        "fig4_2_sequential_unconstrained": ("seed_3joint_sequential.yaml", {"constraints": 0}),
        "fig4_3_chained_unconstrained": ("seed_3joint_unconstrained.yaml", {}),
        # the seed has no recovery from a failed segment: the drifting arm carries on from where it
        # got stuck, as before home_after_failure (docs/learning.md, change 5)
        "fig4_3_chained_unconstrained_no_home_after_failure": ("seed_3joint_unconstrained.yaml",
                                                                {"home_after_failure": False}),
        "fig4_4_chained_constrained": ("seed_3joint_chained.yaml", {}),
        "fig4_5_sequential_constrained": ("seed_3joint_sequential.yaml", {}),
    }
    res = {k: _run(k, c, out, S, o) for k, (c, o) in runs.items()}
    lines += ["## Seed §4.4, Figs. 4.2-4.5: postural drift and memory use (3 joints, P4 = (64, 4, 8, 20000))", "",
              f"{S} path segments each. Heuristic steps are summed over segments 100-{S}.", "",
              "| run | completed | U after 120 segments | U at the end (seed's final count) | heuristic steps, seg >= 100 "
              "| postural error (last 100) | hand effort (last 100) | slew rate % (last 100) |",
              "|---|---|---|---|---|---|---|---|"]
    for k, r in res.items():
        s = r.summary
        u120 = r.rows[min(119, len(r.rows) - 1)].memory_vectors
        lines.append(f"| {k} | {s['completed_segments']}/{s['segments']} | {u120} | {s['memory_vectors']} ({SEED_MEMORY[k]}) | "
                     f"{_heur_after(r, 100)} | {s['postural_error_last_100']:.3f} | {s['hand_effort_last_100']:.4f} | "
                     f"{s['slew_rate_last_100']:.2f} |")
    lines += ["", "Posture plots: `<run>/postures.png` (first and last pass), learning curves `<run>/metrics.png`.", ""]
    # --- Appendix C --------------------------------------------------------------------------
    slews = {}
    variants = {"P4 (C 64, q_h 0.04)": {}, "C 32": {"general": 32}, "q_h 0.02": {"quantization_hand": 0.02},
                "P1 (C 32, q_h 0.04, q_j 0.8)": {"general": 32}}
    variants.pop("P1 (C 32, q_h 0.04, q_j 0.8)")  # identical to "C 32" in this parameterisation
    for label, ov in variants.items():
        name = "appC_" + label.split()[0].replace("(", "") + ("_" + "_".join(f"{k}{v}" for k, v in ov.items()) if ov else "")
        r = res["fig4_4_chained_constrained"] if not ov else _run(name, "seed_3joint_chained.yaml", out, S, ov)
        slews[label] = r.summary["slew_rate_last_100"]
    base = slews["P4 (C 64, q_h 0.04)"]
    lines += ["## Appendix C: generalization slew rate (chained, constrained, steady state = last 100 segments)", "",
              "| parameterization | slew rate % | ratio to P4 |", "|---|---|---|"]
    for label, v in slews.items():
        lines.append(f"| {label} | {v:.2f} | {v / base:.2f} |")
    lines += ["", "Seed: ~11% for P4 (<= 20%), about doubling when C or q_h is halved.", ""]
    # --- Figs. 4.21 / 4.22 ---------------------------------------------------------------------
    S9 = 150 if quick else 300
    r9 = _run("fig4_21_9joint_uncurl", "seed_9joint_uncurl.yaml", out, S9)
    nt = len(r9.planner.cfg["targets"])
    cons, cons_mean = pass_consistency(r9, nt)
    plot_curves(list(range(1, len(cons) + 1)), {"max joint change at the targets": cons,
                                                "mean joint change at the targets": cons_mean},
                out / "fig4_21_9joint_uncurl" / "pass_consistency.png", "pass", "deg",
                "9 joints: change of target postures from the previous pass", logy=True)
    first_pass = r9.rows[:nt]
    settled5 = _settled(cons, 5.0)
    settled_mean = _settled(cons_mean, 1.0)
    s9 = r9.summary
    lines += ["## Figs. 4.21/4.22: 9-joint arm uncurling from a folded start (C 128, M 44000, ratchet)", "",
              f"{S9} segments; {s9['completed_segments']}/{s9['segments']} completed; memory vectors "
              f"{s9['memory_vectors']}; heuristic steps in segments >= 100: {_heur_after(r9, 100)}.", "",
              "First pass (segment, completed, postural error density): " +
              ", ".join(f"({r.segment}, {int(r.completed)}, {r.postural_error:.1f})" for r in first_pass), "",
              f"Postural error density, mean of the last 100 segments: {s9['postural_error_last_100']:.2f}.", "",
              "Change of the postures at the targets from one pass to the next (deg), max over joints and "
              "targets, per pass: " + ", ".join(f"{c:.2f}" for c in cons), "",
              "... and the mean over joints and targets: " + ", ".join(f"{c:.2f}" for c in cons_mean), "",
              f"The max change stays below 5 deg from pass {settled5} (segment {settled5 * nt if settled5 else 'n/a'}); "
              f"the mean change stays below 1 deg from pass {settled_mean} "
              f"(segment {settled_mean * nt if settled_mean else 'n/a'}).", "",
              "Plots: `fig4_21_9joint_uncurl/postures.png`, `pass_consistency.png`, `metrics.png`.", ""]
    # --- Table 4.1: playback training ------------------------------------------------------------
    lines += table_4_1(out, S)
    # --- Table 5.1: K schedule -------------------------------------------------------------------
    lines += table_5_1(out, 60 if quick else 200)
    # --- Section 4.8.12: critic noise ---------------------------------------------------------------
    lines += critic_noise(out, S)
    # --- Long runs ------------------------------------------------------------------------------------
    lines += long_runs(out, 1000 if quick else 5000, 250 if quick else 500)
    lines += scale_50(out, 200 if quick else 1000, 50 if quick else 100)
    lines += parameter_study(out, quick)
    # --- Section 5.5: obstacle avoidance -----------------------------------------------------------
    ro = _run("sec5_5_4joint_obstacle", "seed_4joint_obstacle.yaml", out, 500)
    on = ro.planner.cfg["obstacle_onset"]
    windows = [("40 segments before the obstacle is presented", on - 40, on),
               ("first pass after", on, on + 8), ("segments onset+8 .. onset+40", on + 8, on + 40),
               ("last 40 segments", len(ro.rows) - 40, len(ro.rows))]
    lines += ["## Section 5.5: obstacle avoidance with the learned K field (4 joints)", "",
              f"500 segments, chained; obstacle at {ro.planner.cfg['obstacles']} (radius "
              f"{ro.planner.cfg['obstacle_radius']}) presented to the retina at segment {on}; "
              f"{ro.summary['completed_segments']}/500 completed.", "",
              "| window | mean min clearance (lu) | contact steps | K adjustments | heuristic steps | hand effort "
              "| memory vectors at end |", "|---|---|---|---|---|---|---|"]
    for label, a, b in windows:
        w = ro.rows[a:b]
        lines.append(f"| {label} | {np.nanmean([r.clearance for r in w]):.2f} | {sum(r.contact_steps for r in w)} | "
                     f"{sum(r.k_adjustments for r in w)} | {sum(r.heuristic_steps for r in w)} | "
                     f"{np.mean([r.hand_effort for r in w]):.3f} | {w[-1].memory_vectors} |")
    lines += ["", "Postures: `sec5_5_4joint_obstacle/postures.png` (obstacle drawn grey).", ""]
    # --- ARTFORMS-1 (sections 3.3-3.4, 4.2-4.4, 5.1) ------------------------------------------------
    lines += artforms1_lines(out, quick)
    # --- Robustness suite (generated, untuned arms) ------------------------------------------------
    from artforms_ros.studies.robustness import run_suite

    for family, sub in (("curvate", "robustness"), ("user", "robustness_user")):
        rb = out / sub
        if quick:
            summary = run_suite(rb, segments=300, joints=(3, 6), arms_per_n=1, seeds_per_arm=1, family=family)
        else:
            summary = run_suite(rb, segments=3000, family=family)
        lines += robustness_lines(summary, family, sub)
    lines += [f"Total wall time: {time.perf_counter() - t0:.1f} s.", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines))
    (out / "report.json").write_text(json.dumps({"runs": {k: r.summary for k, r in res.items()}, "slew": slews,
                                                 "nine_joint": s9, "nine_joint_consistency_max": cons, "nine_joint_consistency_mean": cons_mean}, indent=2))
    return report
