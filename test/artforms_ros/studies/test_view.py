"""studies.view / `artforms view`: the arm, its hand path and the targets of a bag as a GIF or an MP4."""

from pathlib import Path

import numpy as np
import pytest

from artforms_ros import bags
from artforms_ros.core.config import load_config
from artforms_ros.core.errors import BagError, ConfigError
from artforms_ros.core.paths import config_file
from artforms_ros.studies.view import view_data, write_view

NAMES = ["joint_1", "joint_2", "joint_3"]


def _bag(path: Path, with_motion: bool = True) -> Path:
    """Two targets (the second re-issued once, as TASK does when PRIM is slow to acknowledge) and
    60 joint_states of a 3-joint arm moving between them."""
    topics = bags.contract_topics(["target", "joint_states"])
    with bags.BagWriter(path, topics) as w:
        w.write_msg("target", 1_000, bags.point(3.0, 25.0, 1.0))
        w.write_msg("target", 300_000_000, bags.point(-3.0, 24.0, 2.0))
        w.write_msg("target", 400_000_000, bags.point(-3.0, 24.0, 2.0))
        for i in range(60 if with_motion else 0):
            t = 10_000_000 * (i + 1)
            q = np.radians([90.0 + 0.5 * i, 120.0 - 0.2 * i, 120.0])
            w.write_msg("joint_states", t, bags.joint_state(NAMES, list(q)))
    return path


def test_a_bag_gives_postures_elbows_and_targets_with_reissues_folded(tmp_path):
    cfg = load_config(config_file("seed_3joint_chained.yaml"))
    d = view_data(_bag(tmp_path / "b"), cfg)
    assert d.theta.shape == (60, 3) and d.joints.shape == (60, 4, 2)
    from artforms_ros.core.arm import PlanarArm

    arm = PlanarArm.from_config(cfg)
    np.testing.assert_allclose(d.joints[:, -1], [arm.hand(th) for th in d.theta])      # the hand by FK
    np.testing.assert_allclose(d.theta[5], np.radians([92.5, 119.0, 120.0]))           # the recorded posture
    assert d.targets.tolist() == [[3.0, 25.0], [-3.0, 24.0]] and d.segments.tolist() == [0, 1]
    assert d.t_s[0] == 0.0 and d.reach == pytest.approx(37.0)
    with pytest.raises(BagError, match="no motion"):
        view_data(_bag(tmp_path / "still", with_motion=False), cfg)


def test_the_gif_has_the_frames_asked_for_and_takes_the_learning_curves(tmp_path):
    from PIL import Image

    from artforms_ros.studies.experiment import run_experiment

    cfg = load_config(config_file("seed_3joint_chained.yaml"))
    d = view_data(_bag(tmp_path / "b"), cfg)
    run_experiment(cfg, segments=3, out_dir=tmp_path / "run", plots=False, progress=False)
    out = write_view(d, tmp_path / "v" / "arm.gif", metrics=tmp_path / "run" / "metrics.csv", frames=12, fps=10)
    with Image.open(out) as im:
        assert im.n_frames == 12 and im.size[0] > im.size[1]          # two panels side by side
    only = write_view(d, tmp_path / "second.gif", frames=50, segments=(1, 1))
    with Image.open(only) as im:
        assert 2 <= im.n_frames <= 32                                    # the samples after the second target
    for kw, said in (({"out": tmp_path / "x.avi"}, "GIF or an MP4"), ({"segments": (5, 7)}, "segments 5:7"),
                     ({"frames": 1}, "frames")):
        args = {"out": tmp_path / "y.gif", **kw}
        with pytest.raises(ConfigError, match=said):
            write_view(d, args.pop("out"), **args)
    assert not any(p.name.startswith(".") for p in tmp_path.rglob("*.gif"))   # no temporary file left


def test_an_mp4_has_the_frames_asked_for():
    """--out NAME.mp4: an H.264 MP4 (ffmpeg from the PATH or imageio-ffmpeg) with one video frame
    per animation frame; no temporary file left."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    import tempfile

    cfg = load_config(config_file("seed_3joint_chained.yaml"))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        out = write_view(view_data(_bag(tmp / "b"), cfg), tmp / "arm.mp4", frames=8, fps=8)
        assert out.read_bytes()[4:8] == b"ftyp"
        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
        assert frames == 8
        assert not any(p.name.startswith(".") for p in tmp.rglob("*.mp4"))


def test_an_mp4_without_any_ffmpeg_says_how_to_get_one(tmp_path, monkeypatch):
    import shutil
    import sys

    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)      # not installed
    cfg = load_config(config_file("seed_3joint_chained.yaml"))
    with pytest.raises(ConfigError, match="pip install imageio-ffmpeg, or write a .gif"):
        write_view(view_data(_bag(tmp_path / "b"), cfg), tmp_path / "arm.mp4", frames=4)
    assert not list(tmp_path.glob("*.mp4")) and not list(tmp_path.glob(".*.mp4"))
