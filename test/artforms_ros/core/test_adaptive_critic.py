"""The adaptive critic (core/adaptive_critic.py; seed §6.3.1, Fig. 6.1): the forward model learns a
known arm's hand step, the confidence rises as it does, the widened cone, both planning paths, the
files beside the LTM, nothing at all with it off, and no link lengths read with it on."""

import math

import numpy as np
import pytest

from artforms_ros.core.adaptive_critic import _fm_learn, fm_predict, _widened_cos90, widened_phi90_deg
from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import load_config
from artforms_ros.core.critics import _critic_accepts
from artforms_ros.core.errors import ConfigError, MemoryFileError
from artforms_ros.core.planner import ArtformsPlanner
from artforms_ros.core.rng import make_state
from planner_testing import assert_same_cmacs, assert_split_equals_fused, assert_truncated_files_refused, split_segment

AC = {"adaptive_critic": True}


@pytest.fixture
def chained(config_dir):
    return load_config(config_dir / "seed_3joint_chained.yaml")


@pytest.fixture
def adaptive(config_dir):
    return load_config(config_dir / "seed_3joint_chained.yaml", AC)


def test_the_forward_model_learns_a_known_arms_hand_step_and_the_confidence_rises(adaptive):
    p = ArtformsPlanner(adaptive)
    arm = p.arm
    gen = np.random.default_rng(3)
    centre = p.home

    def batch(k):
        th = centre + np.radians(gen.uniform(-15.0, 15.0, (k, 3)))
        d = np.radians(gen.uniform(-2.0, 2.0, (k, 3)))
        return th, d

    def error():   # mean relative prediction error on fresh random moves, and the mean confidence there
        th, d = batch(200)
        rel, sig = [], []
        for t, m in zip(th, d):
            s = arm.hand(t + m) - arm.hand(t)
            rel.append(np.linalg.norm(fm_predict(p._ac, t, m) - s) / np.linalg.norm(s))
            sig.append(p._ac.sigma[0])
        return float(np.mean(rel)), float(np.mean(sig))

    e0, s0 = error()
    assert e0 == pytest.approx(1.0) and s0 == 0.0      # an empty model predicts no motion, and knows it
    curve = []
    for _ in range(6):
        th, d = batch(400)
        for t, m in zip(th, d):
            s = arm.hand(t + m) - arm.hand(t)
            _fm_learn(p._ac, t, m, s[0], s[1], adaptive["critic_eta"], adaptive["confidence_eta"])
        curve.append(error())
    errs, sigs = np.array(curve).T
    assert errs[-1] < 0.15 < e0 and errs[-1] < errs[0]        # it learns the hand step
    assert sigs[-1] > 0.7 and sigs[-1] > sigs[0] > s0         # and its confidence rises with it
    # the Jacobian it learned is the arm's, at the centre of the postures it was trained at
    fm_predict(p._ac, centre, np.zeros(3))
    J = arm.jacobian(centre)
    assert np.linalg.norm(p._ac.jac - J) < 0.15 * np.linalg.norm(J)


def test_the_cone_is_widened_by_the_confidence():
    assert widened_phi90_deg(90.0, 0.0) == 180.0
    assert widened_phi90_deg(90.0, 1.0) == 90.0
    assert widened_phi90_deg(90.0, 0.5) == 135.0
    assert widened_phi90_deg(135.0, 0.25) == pytest.approx(180.0 - 45.0 + 33.75)
    assert widened_phi90_deg(60.0, 2.0) == 60.0        # sigma clipped to [0, 1]
    for phi, sig in ((90.0, 0.3), (135.0, 0.8), (45.0, 1.0)):
        assert _widened_cos90(math.cos(math.radians(phi)), sig) == pytest.approx(
            math.cos(math.radians(widened_phi90_deg(phi, sig))))
    st = make_state(0)
    c0, c90 = 1.0, 0.0
    back = (-1.0, 0.1)           # 174 deg off the desired direction (1, 0)
    assert not _critic_accepts(1.0, 0.0, *back, c0, c90, 0.0, st, False, 0.0)     # the analytic cone: no
    assert _critic_accepts(1.0, 0.0, *back, c0, c90, 0.0, st, True, 0.0)          # a naive critic: anything goes
    assert _critic_accepts(1.0, 0.0, 0.0, 0.0, c0, c90, 0.0, st, True, 0.0)       # even a step it cannot predict
    assert _critic_accepts(1.0, 0.0, -0.2, 1.0, c0, c90, 0.0, st, True, 0.5)      # 101 deg inside 135
    assert not _critic_accepts(1.0, 0.0, -1.0, 0.5, c0, c90, 0.0, st, True, 0.5)  # 153 deg outside 135
    assert not _critic_accepts(1.0, 0.0, -0.2, 1.0, c0, c90, 0.0, st, True, 1.0)  # sigma 1: the configured 90


def _run(p, cfg, segments):
    th = p.home.copy()
    out = []
    for k in range(segments):
        tgt = np.array(cfg["targets"][k % len(cfg["targets"])])
        p.begin_segment(p.arm.hand(th), tgt)
        done, _ = p.run_kinematic_segment(th, tgt)
        out.append(p.end_segment(done, segment=k, target_index=k % 8, wall_time_s=0.0))
    return th, out


def test_off_it_is_bit_identical_to_a_configuration_without_the_key(config_dir):
    for name in ("seed_3joint_chained.yaml", "seed_9joint_uncurl.yaml"):
        a = load_config(config_dir / name)
        b = load_config(config_dir / name, {"adaptive_critic": False, "critic_eta": 0.1, "critic_max_gain": 2.0})
        pa, pb = ArtformsPlanner(a), ArtformsPlanner(b)
        assert pa.forward_model is None and pb.forward_model is None
        ta, ma = _run(pa, a, 10)
        tb, mb = _run(pb, b, 10)
        np.testing.assert_array_equal(ta, tb)
        assert repr(ma) == repr(mb)        # (clearance is NaN without obstacles: compared as text)
        np.testing.assert_array_equal(pa.ltm.weights, pb.ltm.weights)
        np.testing.assert_array_equal(pa.ltm.counts, pb.ltm.counts)


def test_propose_observe_equals_the_fused_loop_with_it_on(adaptive):
    a, b = ArtformsPlanner(adaptive), ArtformsPlanner(adaptive)
    # around a plant the test builds: the planner is given its hands, never its links
    assert_split_equals_fused(a, b, 12, plant=PlanarArm.from_config(adaptive))
    assert_same_cmacs([(a.forward_model, b.forward_model), (a.confidence, b.confidence)])
    assert a.forward_model.memory_vectors() > 0 and a.confidence.memory_vectors() > 0


def test_it_persists_beside_the_ltm_a_corrupt_file_is_refused_and_clear_memory_clears_it(adaptive, chained, config_dir,
                                                                                          tmp_path):
    p = ArtformsPlanner(adaptive)
    _run(p, adaptive, 4)
    path = p.save_memory(tmp_path / "m.npz", metadata={"source": "test"})
    fpath, cpath = ArtformsPlanner.memory_file(path, "forward"), ArtformsPlanner.memory_file(path, "confidence")
    assert fpath.name == "m.forward.npz" and cpath.name == "m.confidence.npz" and fpath.is_file() and cpath.is_file()
    q = ArtformsPlanner.from_memory(adaptive, path)
    assert_same_cmacs([(p.ltm, q.ltm), (p.forward_model, q.forward_model), (p.confidence, q.confidence)])
    assert ArtformsPlanner.from_memory(chained, path).forward_model is None    # the analytic critic ignores them
    with pytest.raises(MemoryFileError, match="forward"):     # another forward model structure: refused
        ArtformsPlanner.from_memory(load_config(config_dir / "seed_3joint_chained.yaml", dict(AC, critic_general=16)),
                                    path)
    assert_truncated_files_refused(adaptive, path, (fpath, cpath))
    q.clear_memory()
    assert q.ltm.memory_vectors() == q.forward_model.memory_vectors() == q.confidence.memory_vectors() == 0


@pytest.mark.parametrize("name", ["seed_3joint_chained.yaml", "seed_4joint_chained.yaml"])
def test_on_a_shipped_configuration_it_reads_no_link_lengths_and_completes_segments(config_dir, name):
    cfg = load_config(config_dir / name, AC)
    p = ArtformsPlanner(cfg)
    assert np.all(np.isnan(p.model.links))          # the kernels' model of the arm: no link lengths
    assert p.model.lo is p.arm.arrays.lo            # the stops are the plant's (the ratchet tightens them)
    th, ms = _run(p, cfg, 40)                       # the fused loop: the plant's links are only the world's
    done = [m.completed for m in ms]
    assert np.mean(done[-16:]) == 1.0
    for layer in (p.ltm, p.forward_model, p.confidence):
        assert np.all(np.isfinite(layer.weights))  # a NaN link read anywhere would have spread here
    # propose/observe around a plant the test computes: the planner is given hands, never links
    th = split_segment(p, th, np.array(cfg["targets"][0]), cfg["max_steps_per_segment"], PlanarArm.from_config(cfg))
    assert p.reached(PlanarArm.from_config(cfg).hand(th))


@pytest.mark.parametrize("key,value", [("stall_steps", 4), ("line_guard", 0.5), ("arrival_goals", True),
                                       ("arrival_settle", 10), ("postural_projection", "nullspace"),
                                       ("postural_null_ratio", 1.0), ("agc_max_gain_range", 3.0),
                                       ("obstacles", [[0.0, 20.0]])])
def test_keys_that_need_the_link_lengths_are_refused_naming_the_key(config_dir, key, value):
    with pytest.raises(ConfigError, match=f"{key} = .* needs them .*set {key}: "):
        load_config(config_dir / "seed_3joint_chained.yaml", dict(AC, **{key: value}))
    load_config(config_dir / "seed_3joint_chained.yaml", {key: value})     # fine with the analytic critic
