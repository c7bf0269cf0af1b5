"""``artforms sweep``: a grid over configuration parameters (the seed's §4.8 parameter study), one
in-process run (:func:`~artforms_ros.studies.experiment.run_experiment`) per cell and seed, spread
over a Dask cluster: an embedded ``LocalCluster`` of ``workers`` processes by default, or an
existing scheduler (``scheduler="tcp://host:8786"``) when one machine is not enough.

A cell is one assignment of the grid's keys plus a run seed; its id is a digest of exactly that
(and the base configuration and segments), so a sweep is resumable: ``results.csv`` gets a row
as each run finishes, and a cell with a row already there is not run again. Each row holds the
cell's parameters, the learning summary (:func:`~artforms_ros.core.metrics.summarize`), the
verdict of :func:`~artforms_ros.studies.criteria.judge` and the run's wall time. With two grid
keys, heat maps (mean over seeds) of memory vectors, heuristic density and slew rate are written
as PNG beside the CSV.

Dask is imported only when a sweep runs; the grid, the cells and the results are plain code.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from artforms_ros.core.config import SCHEMA_BY_NAME, load_config
from artforms_ros.core.params import coerce
from artforms_ros.core.errors import ConfigError

__all__ = ["Cell", "parse_grid", "make_cells", "run_cell", "run_sweep", "read_results", "SUMMARY_COLUMNS",
           "HEATMAPS"]

#: the summary figures a row holds (beside the parameters and the verdict)
SUMMARY_COLUMNS = ("segments", "completed_segments", "memory_vectors", "memory_fraction", "heuristic_steps_last_100",
                   "heuristic_density_last_100", "postural_error_last_100", "hand_effort_last_100",
                   "joint_effort_last_100", "slew_rate_last_100", "total_steps")
#: heat maps of a two-key grid: (column, title)
HEATMAPS = (("memory_vectors", "memory vectors"), ("heuristic_density_last_100", "heuristic density (last 100)"),
            ("slew_rate_last_100", "slew rate % (last 100)"))


@dataclass(frozen=True)
class Cell:
    """One run of a sweep: the grid's values for it and its seed."""

    cell_id: str
    params: tuple[tuple[str, Any], ...]
    seed: int

    def overrides(self) -> dict[str, Any]:
        return {**dict(self.params), "seed": self.seed}


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """``KEY=v1,v2,...`` items (a configuration key, `artforms params`) -> {key: values}, each value
    checked against the key's spec. A list value is written in brackets: ``kv=[1,1],[2,1]``."""
    import yaml

    grid: dict[str, list[Any]] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise ConfigError(f"--grid takes KEY=v1,v2,... (a configuration key), got {item!r}")
        if key not in SCHEMA_BY_NAME:
            raise ConfigError(f"--grid {key!r}: not a configuration key (`artforms params` lists them)")
        if key in grid:
            raise ConfigError(f"--grid {key!r} given twice: put all its values in one --grid")
        if key == "seed":
            raise ConfigError("the run seeds are --seeds, not a grid key")
        try:
            values = yaml.safe_load(f"[{text}]")
        except yaml.YAMLError as e:
            raise ConfigError(f"--grid {item!r}: values are not readable ({' '.join(str(e).split())})") from None
        spec = SCHEMA_BY_NAME[key]
        out = []
        for v in values:
            out.append(coerce(spec, v))
        if len({json.dumps(v) for v in out}) != len(out):
            raise ConfigError(f"--grid {key!r}: a value is listed twice ({text})")
        grid[key] = out
    if not grid:
        raise ConfigError("a sweep needs at least one --grid KEY=v1,v2,...")
    return grid


def make_cells(grid: Mapping[str, Sequence[Any]], seeds: Sequence[int], *, base: str, segments: int,
               fixed: Mapping[str, Any] | None = None) -> list[Cell]:
    """Every combination of the grid's values for every seed (seeds innermost). ``fixed`` keys
    (the same in every cell, ``--set``) are part of each cell's id, so a resumed directory never
    mixes two variants."""
    keys = list(grid)
    cells = []
    extra = {"fixed": dict(sorted(fixed.items()))} if fixed else {}
    for combo in itertools.product(*(grid[k] for k in keys)):
        params = tuple(zip(keys, combo))
        for seed in seeds:
            doc = json.dumps({"base": base, "segments": segments, "params": params, "seed": seed, **extra},
                             sort_keys=True)
            cells.append(Cell(hashlib.sha256(doc.encode()).hexdigest()[:12], params, int(seed)))
    return cells


def run_cell(config: str, overrides: Mapping[str, Any], segments: int) -> dict[str, Any]:
    """One run of a sweep (in a Dask worker or in this process): the summary and the verdict."""
    from artforms_ros.core.paths import config_file
    from artforms_ros.studies.criteria import judge
    from artforms_ros.studies.experiment import run_experiment

    cfg = load_config(config_file(config), dict(overrides))
    t0 = time.perf_counter()
    res = run_experiment(cfg, segments=segments, plots=False, progress=False)
    v = judge(res.rows, cfg.n)
    row = {k: res.summary[k] for k in SUMMARY_COLUMNS}
    row.update(converged=v.converged, stable=v.stable, segments_to_converge=v.segments_to_converge,
               wall_time_s=round(time.perf_counter() - t0, 3))
    return row


def _value_text(v: Any) -> str:
    return json.dumps(v) if isinstance(v, (list, dict)) else str(v)


def read_results(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run_sweep(out: Path, grid: Mapping[str, Sequence[Any]], *, config: str, seeds: Sequence[int], segments: int,
              fixed: Mapping[str, Any] | None = None, workers: int | None = None, scheduler: str | None = None,
              stream=None, submit_cell: Callable[..., dict[str, Any]] = run_cell) -> dict[str, Any]:
    """Run every cell not yet in ``out/results.csv`` on Dask (see the module docstring); ``fixed``
    keys go over every cell (``--set``: a grid over a variant of the base configuration). Returns
    {cells, ran, rows (all, as read back), results (the CSV path), plots}."""
    fixed = dict(fixed or {})
    both = sorted(set(fixed) & set(grid))
    if both:
        raise ConfigError(f"{', '.join(both)}: both a grid key and a fixed (--set) key; give it one way")
    stream = stream or sys.stderr
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    load_config(_config_path(config), {**fixed, **{k: v[0] for k, v in grid.items()}})  # a bad value: now, not in a worker
    cells = make_cells(grid, seeds, base=str(config), segments=segments, fixed=fixed)
    path = out / "results.csv"
    old = read_results(path)
    done = {r["cell"] for r in old}
    todo = [c for c in cells if c.cell_id not in done]
    columns = ["cell", *grid, "seed", *SUMMARY_COLUMNS, "converged", "stable", "segments_to_converge", "wall_time_s"]
    if old and list(old[0].keys()) != columns:
        raise ConfigError(f"{path} holds a sweep over other columns ({', '.join(old[0].keys())}); give another --out")
    (out / "sweep.json").write_text(json.dumps({"config": str(config), "segments": segments, "seeds": list(seeds),
                                                "fixed": fixed, "grid": {k: list(v) for k, v in grid.items()}},
                                               indent=1) + "\n")
    print(f"[sweep] {len(cells)} runs ({len(cells) // max(len(seeds), 1)} cells x {len(seeds)} seeds), "
          f"{segments} segments each; {len(cells) - len(todo)} already in {path}, {len(todo)} to run", file=stream,
          flush=True)
    if todo:
        new = not path.is_file() or path.stat().st_size == 0
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns)
            if new:
                w.writeheader()
                f.flush()
            for k, (cell, row) in enumerate(_execute(todo, config, segments, fixed, workers, scheduler, submit_cell), 1):
                w.writerow({"cell": cell.cell_id, **{p: _value_text(v) for p, v in cell.params},
                            "seed": cell.seed, **row})
                f.flush()
                print(f"[sweep] {k}/{len(todo)} {dict(cell.params)} seed {cell.seed}: memory {row['memory_vectors']}, "
                      f"heuristic density {row['heuristic_density_last_100']:.4f}, "
                      f"{'stable' if row['stable'] else 'converged' if row['converged'] else 'not converged'} "
                      f"({row['wall_time_s']:.1f} s)", file=stream, flush=True)
    rows = read_results(path)
    plots = _heatmaps(out, grid, rows) if len(grid) == 2 else []
    return {"cells": len(cells), "ran": len(todo), "rows": rows, "results": path, "plots": plots}


def _config_path(config: str) -> Path:
    from artforms_ros.core.paths import config_file

    return config_file(config)


def _execute(todo: Sequence[Cell], config: str, segments: int, fixed: Mapping[str, Any], workers: int | None,
             scheduler: str | None, submit_cell: Callable[..., dict[str, Any]]) -> Iterable[tuple[Cell, dict[str, Any]]]:
    """(cell, row) as each run finishes, on the embedded or the given Dask cluster."""
    from artforms_ros.studies.cluster import run_on_dask

    jobs = [(c, (str(_config_path(config)), {**fixed, **c.overrides()}, segments)) for c in todo]
    yield from run_on_dask(jobs, submit_cell, workers=workers, scheduler=scheduler, key_prefix="artforms-sweep")


def _heatmaps(out: Path, grid: Mapping[str, Sequence[Any]], rows: Sequence[Mapping[str, str]]) -> list[Path]:
    """Mean over seeds of each HEATMAPS column on the two grid keys, one PNG each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    (kx, xs), (ky, ys) = list(grid.items())
    paths = []
    for col, title in HEATMAPS:
        z = np.full((len(ys), len(xs)), math.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                vals = [float(r[col]) for r in rows if r[kx] == _value_text(x) and r[ky] == _value_text(y)
                        and r[col] not in ("", "nan")]
                if vals:
                    z[i, j] = float(np.mean(vals))
        fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(xs), 1.0 + 0.8 * len(ys)))
        im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [_value_text(x) for x in xs])
        ax.set_yticks(range(len(ys)), [_value_text(y) for y in ys])
        ax.set_xlabel(kx)
        ax.set_ylabel(ky)
        ax.set_title(f"{title}, mean over seeds", fontsize=9)
        for i in range(len(ys)):
            for j in range(len(xs)):
                if math.isfinite(z[i, j]):
                    ax.text(j, i, f"{z[i, j]:.3g}", ha="center", va="center", color="w", fontsize=8)
        fig.colorbar(im, ax=ax)
        fig.tight_layout()
        p = out / f"heatmap_{col}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths.append(p)
    return paths
