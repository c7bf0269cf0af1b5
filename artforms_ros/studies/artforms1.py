"""ARTFORMS-1 against ARTFORMS-2 on the shipped tasks (seed §3.3-3.4, §4.2-4.4, §5.1;
docs/artforms1.md): what the seed reports of its first generation, measured.

Three planners on each task, the same seed and targets:

* ``ARTFORMS-2``: the shipped configuration (postural constraint, its obstacle layer).
* ``ARTFORMS-1``: ``constraints: 0`` (ARTFORMS-1 had no postural constraint, §4.4.1: "ARTFORMS-1
  operates open-loop with respect to posture"), ``dontinhibit: false``, ``dontrepel: false``.
* ``ARTISTS``: ``constraints: 0`` without the two layers (what the inhibitor and the repeller add).

Tasks: the chained octagon with 3 joints (seed_3joint_chained.yaml) and 4 joints
(seed_4joint_chained.yaml), and the 4-joint obstacle task (seed_4joint_obstacle.yaml, the same
arm and targets) with its obstacle presented half way through the run.

The seed's claims checked: habituation freezes trajectories (§3.3.1.1: the inhibitor schedules
the LTM's learning rate down where it was used), chained runs drift in posture (§4.4), and
obstacle avoidance by perturbation consumes memory fast and finds no goal-directed alternative
(§4.2, §5.1). ``run_artforms1_study`` writes ``artforms1.md`` and ``artforms1.png``; ``artforms
reproduce`` includes it as a section.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from artforms_ros.core.config import load_config
from artforms_ros.core.metrics import CODE_SLAP
from artforms_ros.core.paths import config_file
from artforms_ros.studies.experiment import ExperimentResult, run_experiment

#: the configuration keys of each planner compared (over the task's shipped configuration)
VARIANTS: dict[str, dict] = {
    "ARTFORMS-2": {},
    "ARTFORMS-1": {"constraints": 0, "dontinhibit": False, "dontrepel": False},
    "ARTISTS": {"constraints": 0},
}
#: task label -> (configuration, obstacle): None = none, "shipped" = the configuration's obstacle,
#: "path" = an obstacle of the configuration's radius centred on the planner's own second elbow at the
#: target it reached last before the onset in its run of PATH_FROM (the same arm and targets without
#: the obstacle): an obstacle on the habituated trajectory, which SLAP (a contact) must meet
TASKS: dict[str, tuple[str, str | None]] = {
    "3 joints, chained": ("seed_3joint_chained.yaml", None),
    "4 joints, chained": ("seed_4joint_chained.yaml", None),
    "4 joints, shipped obstacle": ("seed_4joint_obstacle.yaml", "shipped"),
    "4 joints, obstacle on its path": ("seed_4joint_obstacle.yaml", "path"),
}
PATH_FROM = "4 joints, chained"
ELBOW = 2     # the joint whose position the "path" obstacle is centred on (the second elbow)
WINDOW = 40   # segments: the windows the table compares


@dataclass
class StudyRun:
    task: str
    variant: str
    obstacle: bool
    onset: int
    result: ExperimentResult


def _slaps(rows) -> int:
    tag = f"{CODE_SLAP}:"
    return sum(int(c.split(":")[1]) for r in rows for c in r.failure_codes.split() if c.startswith(tag))


def _mean_inhibition(run: StudyRun) -> float:
    """The inhibitor's mean output r at the start contexts of the last pass (nan without one)."""
    p = run.result.planner
    if p.inhibitor is None:
        return float("nan")
    tg = np.asarray(p.cfg["targets"], dtype=np.float64)
    post = run.result.end_postures
    rs = []
    for k in range(max(0, len(post) - 1 - len(tg)), len(post) - 1):
        h = p.arm.hand(post[k])
        t = tg[(k + 1) % len(tg)]
        d = (t - h) / max(float(np.linalg.norm(t - h)), 1e-12)
        rs.append(float(np.clip(p.inhibitor.lookup(np.concatenate([d, post[k]]))[0], 0.0, 1.0)))
    return float(np.mean(rs)) if rs else float("nan")


def run_study(out: Path, segments: int = 240) -> list[StudyRun]:
    """Every task under every variant for ``segments`` path segments (the obstacle presented at
    ``segments // 2``), each run's metrics.csv, summary and plots in ``out/<task>_<variant>``."""
    runs: list[StudyRun] = []
    for task, (cfg_name, obstacle) in TASKS.items():
        onset = segments // 2 if obstacle else segments
        for variant, ov in VARIANTS.items():
            over = dict(ov)
            if obstacle:
                over["obstacle_onset"] = onset
            if obstacle == "path":
                free = next(r for r in runs if r.task == PATH_FROM and r.variant == variant).result
                elbow = free.planner.arm.positions(free.end_postures[onset - 1])[ELBOW]
                over["obstacles"] = [[round(float(elbow[0]), 3), round(float(elbow[1]), 3)]]
            cfg = load_config(config_file(cfg_name), over)
            name = f"{task.replace(' ', '').replace(',', '_')}_{variant.lower().replace('-', '')}"
            print(f"[artforms1] {task}, {variant}: {cfg_name} {over or ''} x {segments} segments", flush=True)
            res = run_experiment(cfg, segments=segments, out_dir=out / name, progress=False)
            runs.append(StudyRun(task, variant, obstacle is not None, onset, res))
    return runs


def _f(x: float, fmt: str = ".2f") -> str:
    return "-" if not np.isfinite(x) else format(x, fmt)


def table(runs: list[StudyRun]) -> list[str]:
    """The markdown table of :func:`run_study`'s runs."""
    from artforms_ros.studies.reproduce import pass_consistency

    lines = ["| task | planner | completed | U at end | U growth, last 40 | heuristic density, last 40 | "
             "postural error, first 40 -> last 40 | posture drift at the targets, pass 2 -> last (deg) | "
             "posture change per pass at the targets, last (deg) | "
             "inhibitor r, last pass | obstacle hits (contact steps) first 40 / last 40 after onset | SLAP events | "
             "U growth after onset |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        rows = r.result.rows
        S = len(rows)
        first, last = rows[:WINDOW], rows[-WINDOW:]
        u = [m.memory_vectors for m in rows]
        growth = u[-1] - u[max(0, S - WINDOW - 1)]
        heur = sum(m.heuristic_steps for m in last) / max(1e-9, sum(m.pathlength for m in last))
        pe0 = float(np.mean([m.postural_error for m in first]))
        pe1 = float(np.mean([m.postural_error for m in last]))
        nt = len(r.result.planner.cfg["targets"])
        mx, _ = pass_consistency(r.result, nt)
        post = np.degrees(np.array(r.result.end_postures))
        drift = float(np.abs(post[-nt:] - post[nt:2 * nt]).mean()) if len(post) >= 3 * nt else float("nan")
        if r.obstacle:
            after = rows[r.onset:]
            hits = f"{sum(m.contact_steps for m in after[:WINDOW])} / {sum(m.contact_steps for m in after[-WINDOW:])}"
            slaps = str(_slaps(after)) if r.result.planner.inhibitor is not None or r.result.planner.repeller is not None \
                else "-"
            after_growth = str(u[-1] - u[r.onset - 1])
        else:
            hits, slaps, after_growth = "-", "-", "-"
        lines.append(f"| {r.task} | {r.variant} | {sum(m.completed for m in rows)}/{S} | {u[-1]} | {growth} | "
                     f"{heur:.3f} | {pe0:.1f} -> {pe1:.1f} | {_f(drift, '.1f')} | {_f(mx[-1] if mx else float('nan'), '.2f')} | "
                     f"{_f(_mean_inhibition(r))} | {hits} | {slaps} | {after_growth} |")
    return lines


def _trailing_mean(v: list[float], k: int = 8) -> np.ndarray:
    c = np.cumsum(np.concatenate([[0.0], v]))
    i = np.arange(1, len(v) + 1)
    lo = np.maximum(i - k, 0)
    return (c[i] - c[lo]) / (i - lo)


def plot(runs: list[StudyRun], path: Path) -> Path:
    """Per task (rows): postural error (trailing mean over 8 segments), memory vectors U,
    cumulative heuristic steps and cumulative obstacle hits (contact steps from the onset on),
    one curve per planner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(r.task for r in runs))
    cols = [("postural error density (mean of 8)", lambda r: _trailing_mean([m.postural_error for m in r.result.rows])),
            ("memory vectors U", lambda r: [m.memory_vectors for m in r.result.rows]),
            ("heuristic steps (cumulative)", lambda r: np.cumsum([m.heuristic_steps for m in r.result.rows])),
            ("obstacle hits after the onset (cumulative)",
             lambda r: np.cumsum([m.contact_steps if i >= r.onset else 0 for i, m in enumerate(r.result.rows)]))]
    fig, axes = plt.subplots(len(tasks), len(cols), figsize=(15, 3.0 * len(tasks)), squeeze=False)
    for i, task in enumerate(tasks):
        for j, (label, fn) in enumerate(cols):
            ax = axes[i, j]
            for r in (x for x in runs if x.task == task):
                rows = r.result.rows
                ax.plot([m.segment for m in rows], fn(r), lw=0.9, label=r.variant)
                if r.obstacle and r.variant == "ARTFORMS-2":
                    ax.axvline(r.onset, color="0.5", ls=":", lw=0.8)
            ax.set_title(f"{task}: {label}", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == len(tasks) - 1:
                ax.set_xlabel("path segment", fontsize=7)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def artforms1_section(out: Path, segments: int = 240) -> list[str]:
    """The study as a report section (markdown lines); writes ``out/artforms1.png``."""
    out.mkdir(parents=True, exist_ok=True)
    runs = run_study(out, segments)
    plot(runs, out / "artforms1.png")
    obst = "; ".join(f"{r.variant} {r.result.planner.cfg['obstacles']}" for r in runs if r.task.endswith("its path"))
    return ["## ARTFORMS-1 vs ARTFORMS-2 (seed sections 3.3-3.4, 4.2-4.4, 5.1)", "",
            f"{segments} chained segments per run (seed 0); the obstacle tasks present their obstacle at segment "
            f"{segments // 2}: the one of seed_4joint_obstacle.yaml, or one of its radius on the planner's own "
            f"second elbow at the target it reached last before that in its obstacle-free run ({obst}). ARTFORMS-1 = constraints 0 + inhibitor + repeller; ARTISTS = constraints 0 "
            "alone; ARTFORMS-2 = the shipped configuration. 'posture change per pass' is the largest joint change "
            "of the postures at the targets from one pass to the next in the last pass (0: the trajectories "
            "repeat exactly); 'posture drift' the mean joint difference of the postures at the targets between "
            "the second pass and the last; 'inhibitor r' the inhibitor's mean output at the last pass's segment starts (the "
            "LTM learns at 1 - r there). Heuristic density = heuristic steps per lu of path.", ""] + table(runs) + \
        ["", f"Curves: `artforms1.png`; each run's metrics, summary and posture plots in `{out.name}/<task>_<planner>/`.",
         ""]


def run_artforms1_study(out: Path, segments: int = 240) -> Path:
    """Run the study alone: ``out/artforms1.md`` (the section) and ``out/artforms1.png``."""
    lines = artforms1_section(out, segments)
    report = out / "artforms1.md"
    report.write_text("\n".join(["# ARTFORMS-1 vs ARTFORMS-2", ""] + lines[2:]))
    return report
