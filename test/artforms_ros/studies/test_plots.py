"""studies.plots: the learning curves, the postures and a generic curve plot are written as PNG."""

import numpy as np

from artforms_ros.core.config import load_config
from artforms_ros.core.paths import config_file
from artforms_ros.studies.experiment import run_experiment
from artforms_ros.studies.plots import plot_curves, plot_metrics, plot_postures

PNG = b"\x89PNG\r\n\x1a\n"


def test_metrics_postures_and_curves_are_png_files(tmp_path):
    cfg = load_config(config_file("seed_3joint_chained"))
    res = run_experiment(cfg, segments=16, plots=False, progress=False)
    paths = [plot_metrics(res.rows, tmp_path / "m.png", title="t"),
             plot_postures(res.planner.arm, cfg["targets"], res, tmp_path / "p.png", home=res.planner.home),
             plot_curves([1, 2, 3], {"a": [1.0, 2.0, 4.0], "b": [3.0, 2.0, 1.0]}, tmp_path / "c.png", "x", "y",
                         title="c", logy=True)]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG and len(data) > 2000, p
    assert np.isfinite([r.postural_error for r in res.rows]).all()
