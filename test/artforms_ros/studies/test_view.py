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


def test_obstacles_come_from_the_bag_with_their_radius_and_show_from_when_they_are_presented(tmp_path):
    """An obstacle Point's z > 0 is its radius, else the configuration's obstacle_radius; a latched
    set heard again is one set; a non-finite one is left out. In the GIF the disc appears once
    presented: a frame before it and one after differ where it lies."""
    from PIL import Image

    cfg = load_config(config_file("seed_4joint_obstacle.yaml"))
    names = [f"joint_{i + 1}" for i in range(cfg.n)]
    topics = bags.contract_topics(["target", "joint_states", "obstacle"])
    path = tmp_path / "b"
    with bags.BagWriter(path, topics) as w:
        w.write_msg("target", 1_000, bags.point(3.0, 20.0, 1.0))
        for i in range(40):
            q = np.radians([90.0 + 0.5 * i] + [30.0] * (cfg.n - 1))
            w.write_msg("joint_states", 10_000_000 * (i + 1), bags.joint_state(names, list(q)))
        for t in (200_000_000, 300_000_000):     # presented at 0.2 s, and latched again
            w.write_msg("obstacle", t, bags.point(-10.0, 10.0, 3.0))
            w.write_msg("obstacle", t, bags.point(10.0, 5.0, 0.0))
        w.write_msg("obstacle", t, bags.point(float("nan"), 5.0, 0.0))
    d = view_data(path, cfg)
    assert d.obstacles.tolist() == [[-10.0, 10.0, 3.0], [10.0, 5.0, float(cfg["obstacle_radius"])]]
    np.testing.assert_allclose(d.obstacles_t_s, [0.19, 0.19])        # seconds from the first joint state
    out = write_view(d, tmp_path / "o.gif", frames=10, fps=5)
    with Image.open(out) as im:
        im.seek(0)
        first = np.asarray(im.convert("L"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("L"), dtype=float)
    assert np.abs(first - last).sum() > 0 and (first - last).max() > 50     # a grey disc appeared


def test_a_run_directory_leads_to_its_bag_configuration_and_metrics(tmp_path):
    """view_source: an artforms run directory (run.json) gives its last recorded bag, its
    configuration, namespace and joint names and its metrics.csv, each overridden by what is
    given; a bag path is itself; a run's files without a manifest (artforms experiment) and a run
    never recorded are refused with what to do."""
    from artforms_ros.core.errors import OutputDirError
    from artforms_ros.core.run_dir import record_run
    from artforms_ros.studies.view import view_source

    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.csv").write_text("segment\n")
    record_run(run, {"config": "/x/arm.yaml", "namespace": "/arm", "joint_names": ["a", "b", "c"],
                     "joint_states_topic": "/joint_states", "hand_type": None, "driver": "external"}, tmp_path / "bag1")
    record_run(run, {"config": "/x/arm.yaml", "namespace": "/arm", "joint_names": ["a", "b", "c"],
                     "joint_states_topic": "/joint_states", "hand_type": None, "driver": "external"}, tmp_path / "bag2")
    src = view_source(run)
    assert (src.bag, src.config, src.namespace, src.joint_names) == (tmp_path / "bag2", "/x/arm.yaml", "/arm",
                                                                    ["a", "b", "c"])
    assert src.joint_states_topic == "/joint_states" and src.metrics == run / "metrics.csv" and src.run_dir == run
    mine = view_source(run, config="other.yaml", namespace="/left", joint_names=["x", "y", "z"], metrics="m.csv")
    assert (mine.config, mine.namespace, mine.joint_names, mine.metrics) == ("other.yaml", "/left", ["x", "y", "z"],
                                                                           Path("m.csv"))
    bag = view_source(tmp_path / "some_bag")
    assert bag.bag == tmp_path / "some_bag" and bag.run_dir is None and bag.config == "seed_3joint_chained.yaml"
    exp = tmp_path / "exp"
    exp.mkdir()
    (exp / "metrics.csv").write_text("segment\n")
    with pytest.raises(OutputDirError, match="artforms experiment records no bag"):
        view_source(exp)
    quiet = tmp_path / "quiet"
    record_run(quiet, {"config": "c.yaml"}, None)
    with pytest.raises(OutputDirError, match="recorded no bag"):
        view_source(quiet)


def test_artforms_view_of_a_run_directory_draws_its_bag(tmp_path):
    """`artforms view RUN_DIR` on a run that artforms run recorded: the GIF is written from its
    bag with its curves, and it says which run it drew."""
    import subprocess
    import sys

    from artforms_ros.core.run_dir import record_run

    run = tmp_path / "run"
    from artforms_ros.studies.experiment import run_experiment

    run_experiment(load_config(config_file("seed_3joint_chained.yaml")), segments=3, out_dir=run, plots=False,
                   progress=False)
    record_run(run, {"config": "seed_3joint_chained.yaml", "namespace": "", "joint_names": None,
                     "joint_states_topic": None, "hand_type": None, "driver": "sim"}, _bag(tmp_path / "bag"))
    p = subprocess.run([sys.executable, "-m", "artforms_ros.cli.main", "view", str(run), "--out",
                        str(tmp_path / "v.gif"), "--frames", "6"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "v.gif").is_file() and f"(the run in {run})" in p.stdout, p.stdout
    assert "\r" not in p.stderr and "INFO" not in p.stderr, p.stderr       # off a terminal: plain lines
    assert p.stderr.count("artforms view: frame") == 4, p.stderr
