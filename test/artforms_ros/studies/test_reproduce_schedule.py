"""One --seed drives every random source (cmac_seed derived unless given); kv_schedule."""

import json
from dataclasses import asdict

import pytest

from artforms_ros.core.config import kv_for_segment, load_config
from artforms_ros.core.errors import ConfigError
from artforms_ros.studies.experiment import run_experiment

SKIP = ("wall_time_s",)


def metrics(cfg_dir, segments=40, **over):
    cfg = load_config(cfg_dir / "seed_3joint_chained.yaml", over)
    rows = run_experiment(cfg, segments=segments, progress=False, plots=False).rows
    # as JSON text: exact float repr, and NaN (clearance without obstacles) compares equal
    return [json.dumps({k: float(v) if isinstance(v, float) else v for k, v in asdict(r).items() if k not in SKIP})
            for r in rows]


def test_cmac_seed_follows_seed_unless_given(config_dir):
    f = config_dir / "seed_3joint_chained.yaml"
    assert load_config(f)["cmac_seed"] == 0
    assert load_config(f, {"seed": 5})["cmac_seed"] == 5
    assert load_config(f, {"seed": 2**40 + 3})["cmac_seed"] == 3
    assert load_config(f, {"seed": 5, "cmac_seed": 9})["cmac_seed"] == 9


def test_same_seed_bit_identical_different_seeds_differ(config_dir):
    a = metrics(config_dir, seed=3)
    assert a == metrics(config_dir, seed=3)
    b = metrics(config_dir, seed=4)
    assert a != b
    # the hash tables alone vary a run; the seed reaches them through cmac_seed
    assert metrics(config_dir, seed=3, cmac_seed=4) != a


def test_wander_follows_the_seed(config_dir):
    t = [[(json.loads(r)["target_x"], json.loads(r)["target_y"]) for r in metrics(config_dir, 10, seed=s, wander=2.0)]
         for s in (1, 1, 2)]
    assert t[0] == t[1] and t[0] != t[2]


def test_kv_schedule_rows_flat_form_and_validation(config_dir):
    f = config_dir / "seed_3joint_chained.yaml"
    c = load_config(f, {"kv_schedule": [[10, 1.0, 1.2], [20, 1.0, 1.0]]})
    assert c["kv_schedule"] == [10, 1.0, 1.2, 20, 1.0, 1.0]
    assert load_config(f, {"kv_schedule": [10, 1.0, 1.2, 20, 1.0, 1.0]})["kv_schedule"] == c["kv_schedule"]
    assert [kv_for_segment(c, s) for s in (0, 9, 10, 19, 20, 99)] == [[1, 1]] * 2 + [[1, 1.2]] * 2 + [[1, 1]] * 2
    with pytest.raises(ConfigError, match="rows of 3 numbers"):
        load_config(f, {"kv_schedule": [[10, 1.0]]})
    with pytest.raises(ConfigError, match="increasing"):
        load_config(f, {"kv_schedule": [[10, 1, 1], [5, 1, 1]]})
    with pytest.raises(ConfigError, match=r"\[-100, 100\]"):
        load_config(f, {"kv_schedule": [[0, 1, 500]]})


def test_experiment_applies_the_schedule(config_dir):
    """A K change mid-run moves the posture: the postural error measured against the new K
    jumps at the switch segment, and the planner ends with the scheduled K."""
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", {"kv_schedule": [[30, 1.0, 1.5]]})
    res = run_experiment(cfg, segments=40, progress=False, plots=False)
    assert list(res.planner.kv) == [1.0, 1.5]
    before = max(r.postural_error for r in res.rows[20:30])
    assert res.rows[30].postural_error > 3 * before


def test_table_5_1_section_runs_the_k_phases(tmp_path):
    from artforms_ros.studies.reproduce import SEED_TABLE_5_1, table_5_1

    lines = table_5_1(tmp_path, 16)
    rows = [ln for ln in lines if ln.startswith("| 3 joints") or ln.startswith("| 4 joints")]
    assert len(rows) == sum(len(p) for _, p in SEED_TABLE_5_1.values()) == 10
    u = [int(r.split("|")[4]) for r in rows[:5]]
    assert u == sorted(u) and u[0] > 0            # memory never shrinks across the phases
    assert "| [1.0, 1.0, 1.2] | 1494 |" in rows[1]  # the seed's K (base joint included) and U beside ours
    assert (tmp_path / "table5_1_3joint" / "metrics.csv").is_file()
