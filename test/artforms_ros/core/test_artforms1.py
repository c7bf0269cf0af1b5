"""ARTFORMS-1's inhibitor and repeller (core/artforms1.py; seed §3.3-3.4): what each layer
learns, how the LTM takes it, both planning paths, persistence, and nothing at all with the
flags at their defaults."""

import numpy as np
import pytest

from artforms_ros.core.artforms1 import _inhibit, _repel
from artforms_ros.core.config import NOT_APPLICABLE, load_config, planner_memory_bytes
from artforms_ros.core.errors import MemoryFileError
from artforms_ros.core.metrics import A_CODES, CODE_SLAP
from artforms_ros.core.planner import ArtformsPlanner, Proposal
from artforms_ros.studies.experiment import run_experiment
from planner_testing import assert_same_cmacs, assert_split_equals_fused, assert_truncated_files_refused

A1 = {"constraints": 0, "dontinhibit": False, "dontrepel": False}


@pytest.fixture
def chained(config_dir):
    return load_config(config_dir / "seed_3joint_chained.yaml")


@pytest.fixture
def a1(config_dir):
    return load_config(config_dir / "seed_3joint_chained.yaml", A1)


def _context(p, theta, direction):
    return np.concatenate([np.asarray(direction, dtype=np.float64), np.asarray(theta, dtype=np.float64)])


def test_the_inhibitor_rises_toward_one_with_visits_and_falls_to_zero_on_slap(a1):
    p = ArtformsPlanner(a1)
    x = _context(p, p.home, [0.6, 0.8])
    eta_inh = a1["inhibitor_eta"]
    rates = [_inhibit(p._a1, x, False, eta_inh) for _ in range(40)]
    r = 1.0 - np.array(rates)
    # rectangular fields: each visit moves the output at x a share eta_inh of the way to 1.0
    np.testing.assert_allclose(r, 1.0 - (1.0 - eta_inh) ** np.arange(1, 41), rtol=1e-9)
    assert r[-1] > 0.85 and np.all(np.diff(r) > 0)
    assert p.inhibitor.lookup(x)[0] == pytest.approx(r[-1])
    assert _inhibit(p._a1, x, True, eta_inh) == pytest.approx(1.0)   # SLAP: trained to 0 at rate 1.0
    assert abs(p.inhibitor.lookup(x)[0]) < 1e-12
    # a context sharing no cell is untouched; one sharing some is lowered with it (generalization)
    assert p.inhibitor.lookup(_context(p, p.home + 1.0, [0.6, 0.8]))[0] == 0.0


def test_the_ltm_learns_at_one_minus_the_inhibitor_output(a1, config_dir):
    th0 = np.radians([90.0, 120.0, 120.0])
    th1 = th0 + np.radians([0.5, -0.4, 0.3])
    for cfg in (a1, load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0})):   # no postural step
        p = ArtformsPlanner(cfg)
        h0, h1 = p.arm.hand(th0), p.arm.hand(th1)
        s = (h1 - h0) / np.linalg.norm(h1 - h0)
        x = _context(p, th0, s)     # the observed context train_exemplar learns at
        if p.inhibitor is not None:
            p.inhibitor.learn(x, [0.7], eta=1.0)
        p.train_exemplar(th0, h0, th1, h1)
        eta = p.ltm.lookup(x) / (th1 - th0)      # an empty LTM learns eta * the move at x
        if p.inhibitor is None:
            np.testing.assert_allclose(eta, cfg["eta"], rtol=1e-9)
        else:
            r = 0.7 + cfg["inhibitor_eta"] * (1.0 - 0.7)     # the inhibitor learns first, then the LTM
            np.testing.assert_allclose(eta, 1.0 - r, rtol=1e-9)
            assert p.inhibitor.lookup(x)[0] == pytest.approx(r)


def test_the_repeller_holds_the_negated_move_after_slap_and_decays_over_visits(a1):
    p = ArtformsPlanner(a1)
    x = _context(p, p.home, [0.0, 1.0])
    move = np.radians([1.0, -2.0, 0.5])
    _repel(p._a1, x, move, True, a1["repeller_decay"])
    np.testing.assert_allclose(p.repeller.lookup(x), -move, rtol=1e-12)
    for k in range(1, 11):
        _repel(p._a1, x, move, False, a1["repeller_decay"])
        np.testing.assert_allclose(p._a1.rep_out, -move * (1.0 - a1["repeller_decay"]) ** k, rtol=1e-9)
    assert p.repeller.memory_vectors() == a1["repeller_general"]


def test_a_step_into_an_obstacle_slaps_both_layers_and_the_ltm_learns_the_sum(a1):
    """SLAP on the step just executed: the inhibitor at the step's context goes to 0, the repeller
    takes the negated move, and the LTM learns the move plus the repeller's output (= 0) at rate
    1 - 0 = 1."""
    p = ArtformsPlanner(a1)
    th0 = p.home.copy()
    th1 = th0 + np.radians([0.6, 0.3, -0.4])
    h0, h1 = p.arm.hand(th0), p.arm.hand(th1)
    p.ltm.learn(_context(p, th0, (h1 - h0) / np.linalg.norm(h1 - h0)), th1 - th0, eta=1.0)   # a habit here
    p.add_obstacle(p.arm.positions(th1)[2], radius=0.5)        # on the second elbow after the step
    assert p.clearance(th1) < 0.0
    p.begin_segment(h0, a1["targets"][0])
    prop = p.propose(th0, h0)
    step = Proposal(command=th1, ok=True, heuristic=False, direction=prop.direction)
    assert p.observe(th0, h0, th1, h1, step) == 0
    assert p.acc[A_CODES + CODE_SLAP] == 1.0
    m = p.end_segment(False, segment=0, target_index=0, wall_time_s=0.0)
    assert f"{CODE_SLAP}:1" in m.failure_codes and m.contact_steps == 1
    x = _context(p, th0, (h1 - h0) / np.linalg.norm(h1 - h0))
    assert abs(p.inhibitor.lookup(x)[0]) < 1e-12
    np.testing.assert_allclose(p.repeller.lookup(x), -(th1 - th0), rtol=1e-9)
    np.testing.assert_allclose(p.ltm.lookup(x), 0.0, atol=1e-12)    # the habit erased at rate 1
    # a step clear of the obstacle: no SLAP, the repeller decays there
    th2 = th0 - np.radians([6.0, 3.0, -4.0])
    assert p.clearance(th2) > 0.0
    p.begin_segment(h0, a1["targets"][0])
    p.observe(th0, h0, th2, p.arm.hand(th2), Proposal(command=th2, ok=True, heuristic=False, direction=prop.direction))
    assert p.acc[A_CODES + CODE_SLAP] == 0.0


def test_the_recall_is_the_ltm_plus_the_repeller(a1, config_dir):
    """With an empty LTM, a move stored in the repeller alone is recalled (and AGC-scaled) as an LTM move."""
    p = ArtformsPlanner(a1)
    th = p.home.copy()
    h = p.arm.hand(th)
    tgt = np.array(a1["targets"][0])
    p.begin_segment(h, tgt)
    d = (tgt - h) / np.linalg.norm(tgt - h)
    m = np.linalg.pinv(p.arm.jacobian(th)) @ d          # a joint move that steps the hand toward the target
    p.repeller.learn(_context(p, th, d), m, eta=1.0)
    prop = p.propose(th, h)
    assert prop.ok and not prop.heuristic
    dth = prop.command - th
    assert abs(np.dot(dth, m) / (np.linalg.norm(dth) * np.linalg.norm(m)) - 1.0) < 1e-9
    # the same planner without the repeller has no data there and asks a heuristic
    q = ArtformsPlanner(load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0}))
    q.begin_segment(h, tgt)
    assert q.propose(th, h).heuristic


def test_the_flags_at_their_defaults_build_nothing_and_change_nothing(chained, config_dir, tmp_path):
    explicit = load_config(config_dir / "seed_3joint_chained.yaml", {"dontinhibit": True, "dontrepel": True})
    assert chained["dontinhibit"] and chained["dontrepel"] and explicit == chained
    assert planner_memory_bytes(chained) == 20000 * ((8 * 3 + 5) + (8 * 2 + 5)) + 10000 * (8 + 5)
    assert not any("dontinhibit" in k or "dontrepel" in k for k in NOT_APPLICABLE)   # built, not "not applicable"
    rows, weights = [], []
    for cfg in (chained, explicit):
        res = run_experiment(cfg, segments=16, progress=False)
        assert res.planner.inhibitor is None and res.planner.repeller is None
        assert res.planner._a1 is None   # the kernels get None: nothing to type on each call
        rows.append([(m.steps, m.postural_error, m.memory_vectors, m.failure_codes) for m in res.rows])
        weights.append(res.planner.ltm.weights.copy())
        path = res.planner.save_memory(tmp_path / "m.npz")
        assert not ArtformsPlanner.memory_file(path, "inhibitor").exists() and not ArtformsPlanner.memory_file(path, "repeller").exists()
    assert rows[0] == rows[1]
    np.testing.assert_array_equal(weights[0], weights[1])


def test_propose_observe_equals_the_fused_loop_with_the_layers_on(a1):
    a, b = ArtformsPlanner(a1), ArtformsPlanner(a1)
    elbow = a.arm.positions(a.home)[2]
    for p in (a, b):
        p.add_obstacle(elbow + np.array([0.5, 0.0]), radius=1.0)   # where the arm starts: SLAP at once
    slaps = []
    assert_split_equals_fused(a, b, 10, each=lambda p: slaps.append(int(p.acc[A_CODES + CODE_SLAP])))
    assert sum(slaps) > 0
    assert_same_cmacs([(a.inhibitor, b.inhibitor), (a.repeller, b.repeller)])
    assert a.repeller.memory_vectors() > 0 and a.inhibitor.memory_vectors() > 0


def test_the_layers_persist_beside_the_ltm_and_a_corrupt_one_is_refused(a1, config_dir, tmp_path):
    p = ArtformsPlanner(a1)
    th = p.home.copy()
    for k in range(4):
        tgt = np.array(a1["targets"][k])
        p.begin_segment(p.arm.hand(th), tgt)
        p.run_kinematic_segment(th, tgt)
    x = _context(p, p.home, [0.0, 1.0])
    p.repeller.learn(x, [0.01, -0.02, 0.03], eta=1.0)
    path = p.save_memory(tmp_path / "m.npz", metadata={"source": "test"})
    ipath, rpath = ArtformsPlanner.memory_file(path, "inhibitor"), ArtformsPlanner.memory_file(path, "repeller")
    assert ipath.name == "m.inhibitor.npz" and rpath.name == "m.repeller.npz" and ipath.is_file() and rpath.is_file()
    q = ArtformsPlanner.from_memory(a1, path)
    assert_same_cmacs([(p.ltm, q.ltm), (p.inhibitor, q.inhibitor), (p.repeller, q.repeller)])
    assert q.inhibitor.memory_vectors() > 0
    # an ARTFORMS-2 configuration reads the same LTM and leaves the layers' files alone
    assert ArtformsPlanner.from_memory(load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0}),
                                       path).inhibitor is None
    # another inhibitor structure: refused, naming the file
    with pytest.raises(MemoryFileError, match="inhibitor"):
        ArtformsPlanner.from_memory(load_config(config_dir / "seed_3joint_chained.yaml", dict(A1, inhibitor_general=16)),
                                    path)
    assert_truncated_files_refused(a1, path, (ipath, rpath))
    # clearing the memory clears the layers too (a habituated inhibitor would freeze an empty LTM)
    q.clear_memory()
    assert q.ltm.memory_vectors() == q.inhibitor.memory_vectors() == q.repeller.memory_vectors() == 0
