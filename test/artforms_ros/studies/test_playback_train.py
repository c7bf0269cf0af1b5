"""Playback training from bags: the curated sample in bags/, a bag holding only joint_states +
hand_position (as from a real arm), one with joint_states only, a mismatched memory, the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from artforms_ros import bags
from artforms_ros.core.cmac import CMAC
from artforms_ros.core.config import load_config
from artforms_ros.core.errors import BagError, MemoryFileError
from artforms_ros.studies.experiment import run_experiment
from artforms_ros.core.paths import config_file
from artforms_ros.studies.playback import extract_motion, train_from_bag

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / "bags" / "sample_3joint_chained"


@pytest.fixture(scope="module")
def cfg():
    return load_config(config_file("seed_3joint_chained.yaml"))


@pytest.fixture(scope="module")
def trained(cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("pb") / "trained.npz"
    return train_from_bag(SAMPLE, cfg, out=out), out


def test_sample_bag_is_small_and_complete():
    assert sum(f.stat().st_size for f in SAMPLE.iterdir()) <= 5 * 1024 * 1024
    info = bags.bag_info(SAMPLE)
    assert info.topics["/joint_states"].count > 1000 and info.topics["/hand_position"].count > 1000
    assert (ROOT / "bags" / "README.md").is_file()


def test_sample_playback_grows_memory_and_cuts_fewer_heuristic_steps(cfg, trained):
    res, out = trained
    assert res.memory_vectors_before == 0
    assert res.memory_vectors_after > 500
    assert res.steps_trained > 1000 and res.stats.rejected == 0
    mem = CMAC.load(out)
    assert mem.memory_vectors() == res.memory_vectors_after
    empty = run_experiment(cfg, segments=16, plots=False, progress=False)
    warm = run_experiment(cfg, segments=16, ltm=CMAC.load(out), plots=False, progress=False)
    h_empty = sum(r.heuristic_steps for r in empty.rows)
    h_warm = sum(r.heuristic_steps for r in warm.rows)
    assert h_warm < h_empty, (h_warm, h_empty)
    assert warm.summary["completed_segments"] == 16


def _copy_topics(src: Path, dst: Path, topics: list[str], rename: dict[str, str] | None = None):
    """A bag holding only ``topics`` of ``src`` (optionally with other joint names / order)."""
    info = bags.bag_info(src)
    spec = {t: (info.topics[t].msgtype, "sensor_data") for t in topics}
    with bags.BagWriter(dst, spec) as w:
        for topic, t, msg in bags.read_messages(src, topics):
            if rename and topic == "/joint_states":
                names = [rename[n] for n in msg.name][::-1]
                msg = bags.joint_state(names, np.asarray(msg.position)[::-1], stamp_ns=t)
            w.write_msg(topic, t, msg)


def test_bag_with_only_joint_states_and_hand_position(cfg, tmp_path, trained):
    real = tmp_path / "real_arm"
    # a "real arm" recording: two topics, its own joint names, reversed order in each message
    _copy_topics(SAMPLE, real, ["/joint_states", "/hand_position"],
                 rename={"joint_1": "shoulder", "joint_2": "elbow", "joint_3": "wrist"})
    assert set(bags.bag_info(real).topics) == {"/joint_states", "/hand_position"}
    res = train_from_bag(real, cfg, joint_names=["shoulder", "elbow", "wrist"])
    ref, _ = trained
    assert res.steps_trained == ref.steps_trained and res.memory_vectors_after == ref.memory_vectors_after
    # only joint_states: the hand comes from the configuration's kinematics
    js_only = tmp_path / "js_only"
    _copy_topics(SAMPLE, js_only, ["/joint_states"])
    res2 = train_from_bag(js_only, cfg)
    assert res2.steps_trained > 1000 and res2.memory_vectors_after > 500


def test_memory_in_and_mismatch(cfg, trained, tmp_path):
    res, out = trained
    again = train_from_bag(SAMPLE, cfg, memory=out, out=tmp_path / "again.npz")
    assert again.memory_vectors_before == res.memory_vectors_after
    assert again.memory_vectors_after >= again.memory_vectors_before
    nine = load_config(config_file("seed_9joint_uncurl.yaml"))
    with pytest.raises(MemoryFileError, match="different CMAC"):
        train_from_bag(SAMPLE, nine, memory=out)
    with pytest.raises(BagError, match="3 joints"):
        train_from_bag(SAMPLE, nine)


def test_playback_cli(tmp_path, capsys):
    from artforms_ros.cli.main import main

    out = tmp_path / "cli.npz"
    assert main(["playback", str(SAMPLE), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "memory vectors: 0 before," in text and "messages rejected" in text
    assert CMAC.load(out).memory_vectors() > 0
    assert main(["playback", str(SAMPLE), "--out", str(tmp_path / "x.npz"), "--memory", str(out),
                 "--config", "seed_9joint_uncurl.yaml"]) == 2     # mismatched memory: refused clearly
    assert "different CMAC" in capsys.readouterr().err


def test_extract_sample_motion_is_one_clean_stretch():
    st = extract_motion(SAMPLE)
    assert st.stats.rejected == 0 and st.stats.unmatched == 0
    assert sum(len(s) for s in st) == st.stats.accepted > 1000
