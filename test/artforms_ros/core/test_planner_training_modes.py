"""Endpoint control (dontnormalize, teacher 3) and the retraining rules (dontretrain, nodot) of
Appendix F: the contexts each learns and recalls at, what each refuses to learn, both planning
paths, and the keys refused together when they contradict each other."""

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import NOT_APPLICABLE, describe_parameters, load_config
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.metrics import CODE_JOINT_DOT, CODE_NO_RETRAIN, CODE_OK
from artforms_ros.core.planner import ArtformsPlanner, Proposal
from artforms_ros.studies.experiment import run_experiment
from planner_testing import assert_split_equals_fused

ENDPOINT = {"dontnormalize": True, "teacher": 3}
TH0 = np.radians([90.0, 120.0, 120.0])
MOVE = np.radians([0.5, -0.4, 0.3])


@pytest.fixture
def chained(config_dir):
    return load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0})   # no postural step


def _step(p, th0, move):
    th1 = th0 + move
    return th1, p.arm.hand(th0), p.arm.hand(th1)


def test_none_of_the_appendix_f_training_keys_is_listed_as_not_built():
    assert not any(k in key for key in NOT_APPLICABLE for k in ("dontnormalize", "nodot", "dontretrain"))
    text = "\n".join(describe_parameters())
    assert "dontnormalize" in text and "dontretrain" in text and "nodot" in text and "not built" not in text


def test_endpoint_control_and_teacher_3_are_one_mode_and_refused_apart(config_dir):
    f = config_dir / "seed_3joint_chained.yaml"
    with pytest.raises(ConfigError, match="set teacher: 3"):
        load_config(f, {"dontnormalize": True})
    with pytest.raises(ConfigError, match="set dontnormalize: true"):
        load_config(f, {"teacher": 3})
    assert load_config(f, ENDPOINT)["teacher"] == 3


def test_endpoint_control_learns_at_the_hand_displacement_and_recalls_it_unscaled(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", dict(ENDPOINT, constraints=0))
    p = ArtformsPlanner(cfg)
    th1, h0, h1 = _step(p, TH0, MOVE)
    assert p.train_exemplar(TH0, h0, th1, h1) == CODE_OK
    s = h1 - h0                                   # lu, not its direction
    x_disp = np.concatenate([s, TH0])
    x_unit = np.concatenate([s / np.linalg.norm(s), TH0])
    got = p.ltm.lookup(x_disp)
    np.testing.assert_allclose(got, cfg["eta"] * MOVE, rtol=1e-9)   # an empty LTM learns eta * the move there
    # the unit direction is another context: it shares only some of the cells
    assert np.linalg.norm(s) < 0.5 and np.linalg.norm(p.ltm.lookup(x_unit)) < 0.9 * np.linalg.norm(got)
    # asked for that displacement from TH0, the planner takes the recall as recalled (no AGC)
    for _ in range(200):
        p.train_exemplar(TH0, h0, th1, h1)
    p.begin_segment(h0, h0 + s)
    prop: Proposal = p.propose(TH0, h0)
    assert prop.ok and not prop.heuristic
    np.testing.assert_allclose(np.asarray(prop.command) - TH0, p.ltm.lookup(x_disp), rtol=1e-9)


def test_endpoint_control_completes_the_chained_task_and_both_paths_agree(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", ENDPOINT)
    res = run_experiment(cfg, segments=120, progress=False, plots=False)
    assert all(m.completed for m in res.rows[-40:])
    # the desired displacement is at most a hand step, and the distance left near the target
    p = res.planner
    h = p.arm.hand(p.home)
    for d, want in ((10.0, cfg["step_length"]), (0.3 * cfg["step_length"], 0.3 * cfg["step_length"])):
        p.begin_segment(h, h + np.array([d, 0.0]))
        p.propose(p.home, h)
        assert np.linalg.norm(p.ws.xd[:2]) == pytest.approx(want, rel=1e-9)
    assert_split_equals_fused(ArtformsPlanner(cfg), ArtformsPlanner(cfg), 10, plant=PlanarArm.from_config(cfg))


def test_dontretrain_learns_a_context_once_and_counts_the_refusals(chained, config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0, "dontretrain": True})
    p = ArtformsPlanner(cfg)
    th1, h0, h1 = _step(p, TH0, MOVE)
    codes = [p.train_exemplar(TH0, h0, th1, h1) for _ in range(6)]
    # the first trainings fill the context until its recall passes the no-data test; then none
    assert codes[0] == CODE_OK and codes[-1] == CODE_NO_RETRAIN
    w = p.ltm.weights.copy()
    assert p.train_exemplar(TH0, h0, th1, h1) == CODE_NO_RETRAIN
    np.testing.assert_array_equal(p.ltm.weights, w)
    # as shipped, the same step is learned every time
    q = ArtformsPlanner(chained)
    assert all(q.train_exemplar(TH0, h0, th1, h1) == CODE_OK for _ in range(6))


def _two_ways(cfg):
    """Two moves with (to first order) the same hand step, one the other's reverse in the hand's
    null space: the same context, joint changes pointing against each other."""
    J = PlanarArm.from_config(cfg).jacobian(TH0)
    null = np.linalg.svd(J)[2][-1]
    k = 3.0 * np.linalg.norm(MOVE)
    return MOVE + k * null, MOVE - k * null


def test_the_dot_product_rule_refuses_a_move_against_the_stored_one_and_learns_one_along_it(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0, "nodot": False})
    m1, m2 = _two_ways(cfg)
    assert np.dot(m1, m2) < 0.0
    p = ArtformsPlanner(cfg)
    t1, h0, h1 = _step(p, TH0, m1)
    t2, _, h2 = _step(p, TH0, m2)
    for _ in range(20):
        assert p.train_exemplar(TH0, h0, t1, h1) == CODE_OK
    x2 = np.concatenate([(h2 - h0) / np.linalg.norm(h2 - h0), TH0])
    assert np.dot(p.ltm.lookup(x2), m2) < 0.0          # stored there: a move against m2
    w = p.ltm.weights.copy()
    assert p.train_exemplar(TH0, h0, t2, h2) == CODE_JOINT_DOT
    np.testing.assert_array_equal(p.ltm.weights, w)
    assert p.train_exemplar(TH0, h0, t1, h1) == CODE_OK      # along it: learned
    # with nodot (the default) the same move is learned
    q = ArtformsPlanner(load_config(config_dir / "seed_3joint_chained.yaml", {"constraints": 0}))
    for _ in range(20):
        q.train_exemplar(TH0, h0, t1, h1)
    w = q.ltm.weights.copy()
    assert q.train_exemplar(TH0, h0, t2, h2) == CODE_OK and not np.array_equal(q.ltm.weights, w)
