"""studies.sweep / `artforms sweep`: the grid, the cells, a resumable 4-cell sweep on an embedded
Dask cluster of 2 workers, and the same through a scheduler and a worker started separately."""

from pathlib import Path

import pytest

from artforms_ros.core.errors import ConfigError
from artforms_ros.studies.sweep import make_cells, parse_grid, read_results, run_cell, run_sweep

ROOT = Path(__file__).resolve().parents[3]
SEGMENTS = 24


def test_the_grid_takes_configuration_keys_and_checks_their_values():
    g = parse_grid(["general=32,64", "quantization_hand=0.02, 0.04", "kv=[1, 1],[2, 1]"])
    assert g == {"general": [32, 64], "quantization_hand": [0.02, 0.04], "kv": [[1.0, 1.0], [2.0, 1.0]]}
    for bad, said in ((["genral=32"], "not a configuration key"), (["general=32", "general=64"], "given twice"),
                      (["seed=1,2"], "--seeds"), (["general=32,32"], "listed twice"), (["general"], "KEY=v1"),
                      (["eta=0.5,7"], "eta"), ([], "at least one")):
        with pytest.raises(ConfigError, match=said):
            parse_grid(bad)


def test_cells_are_every_combination_for_every_seed_with_stable_ids():
    g = {"general": [32, 64], "quantization_hand": [0.02, 0.04, 0.08]}
    cells = make_cells(g, [0, 1], base="seed_3joint_chained.yaml", segments=100)
    assert len(cells) == 12 and len({c.cell_id for c in cells}) == 12
    assert cells == make_cells(g, [0, 1], base="seed_3joint_chained.yaml", segments=100)
    assert {c.cell_id for c in make_cells(g, [0, 1], base="seed_3joint_chained.yaml", segments=200)}.isdisjoint(
        c.cell_id for c in cells)                                       # another length: other runs
    assert cells[1].overrides() == {"general": 32, "quantization_hand": 0.02, "seed": 1}


def test_a_four_cell_sweep_on_two_workers_is_resumable_and_draws_its_heat_maps(tmp_path):
    grid = parse_grid(["general=32,64", "quantization_hand=0.02,0.04"])
    res = run_sweep(tmp_path, grid, config="seed_3joint_chained.yaml", seeds=[0], segments=SEGMENTS, workers=2)
    assert res["cells"] == 4 and res["ran"] == 4 and len(res["rows"]) == 4
    assert {(r["general"], r["quantization_hand"]) for r in res["rows"]} == {("32", "0.02"), ("32", "0.04"),
                                                                             ("64", "0.02"), ("64", "0.04")}
    assert all(int(r["segments"]) == SEGMENTS for r in res["rows"])
    assert [p.name for p in res["plots"]] == ["heatmap_memory_vectors.png", "heatmap_heuristic_density_last_100.png",
                                              "heatmap_slew_rate_last_100.png"]
    assert all(p.stat().st_size > 0 for p in res["plots"])
    # what a worker ran is what this process runs for the same cell
    row = next(r for r in res["rows"] if r["general"] == "64" and r["quantization_hand"] == "0.04")
    here = run_cell(str(ROOT / "config" / "seed_3joint_chained.yaml"),
                    {"general": 64, "quantization_hand": 0.04, "seed": 0}, SEGMENTS)
    assert int(row["memory_vectors"]) == here["memory_vectors"] and int(row["total_steps"]) == here["total_steps"]
    # resumable: nothing is run again; a second seed runs only its own cells
    again = run_sweep(tmp_path, grid, config="seed_3joint_chained.yaml", seeds=[0], segments=SEGMENTS, workers=2)
    assert again["ran"] == 0 and len(read_results(tmp_path / "results.csv")) == 4
    more = run_sweep(tmp_path, grid, config="seed_3joint_chained.yaml", seeds=[0, 1], segments=SEGMENTS, workers=2)
    assert more["ran"] == 4 and len(more["rows"]) == 8
    with pytest.raises(ConfigError, match="other columns"):
        run_sweep(tmp_path, parse_grid(["eta=0.25,0.5"]), config="seed_3joint_chained.yaml", seeds=[0],
                  segments=SEGMENTS, workers=1)


def test_a_sweep_runs_on_a_scheduler_and_worker_started_separately(tmp_path):
    from dask_testing import dask_scheduler

    with dask_scheduler(tmp_path) as address:
        res = run_sweep(tmp_path / "out", parse_grid(["general=32,64"]), config="seed_3joint_chained.yaml",
                        seeds=[0], segments=SEGMENTS, scheduler=address)
    assert res["ran"] == 2 and len(res["rows"]) == 2 and res["plots"] == []      # one key: no heat map


def test_fixed_keys_go_over_every_cell_and_into_its_id(tmp_path):
    """--set memsize=5000 over a one-key grid: every run has the fixed memory size (u = U / 5000), the
    cells are other cells than the same grid without it, and a key both fixed and in the grid is
    refused before anything runs."""
    g = {"general": [32, 64]}
    plain = make_cells(g, [0], base="seed_3joint_chained.yaml", segments=SEGMENTS)
    fixed = make_cells(g, [0], base="seed_3joint_chained.yaml", segments=SEGMENTS, fixed={"memsize": 5000})
    assert {c.cell_id for c in plain}.isdisjoint(c.cell_id for c in fixed)
    res = run_sweep(tmp_path, g, config="seed_3joint_chained.yaml", seeds=[0], segments=SEGMENTS, workers=1,
                    fixed={"memsize": 5000})
    assert res["ran"] == 2
    for r in res["rows"]:
        assert float(r["memory_fraction"]) == pytest.approx(int(r["memory_vectors"]) / 5000, abs=1e-6)
    with pytest.raises(ConfigError, match="both a grid key and a fixed"):
        run_sweep(tmp_path / "x", g, config="seed_3joint_chained.yaml", seeds=[0], segments=SEGMENTS,
                  fixed={"general": 32})
    with pytest.raises(ConfigError):
        run_sweep(tmp_path / "y", g, config="seed_3joint_chained.yaml", seeds=[0], segments=SEGMENTS,
                  fixed={"memsize": -1})
