"""studies.ik_compare: ikpy (an IK library from PyPI) on the planner's arm and targets, for
`artforms bench`'s side-by-side figures."""

import math
import sys

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import load_config
from artforms_ros.core.paths import config_file


@pytest.mark.parametrize("name", ["seed_3joint_chained.yaml", "seed_9joint_uncurl.yaml"])
def test_the_ikpy_chain_is_the_planners_arm(name):
    """Forward kinematics of the ikpy chain equals PlanarArm.hand (the seed's convention, 180 deg
    straight) on random postures inside the stops; its bounds are the stops; the conversions
    invert each other."""
    pytest.importorskip("ikpy")
    from artforms_ros.studies.ik_compare import from_ikpy, ikpy_chain, to_ikpy

    arm = PlanarArm.from_config(load_config(config_file(name)))
    chain = ikpy_chain(arm)
    rng = np.random.default_rng(3)
    for _ in range(20):
        theta = rng.uniform(arm.min_joints, arm.max_joints)
        hand = chain.forward_kinematics(to_ikpy(theta))[:3, 3]
        np.testing.assert_allclose(hand[:2], arm.hand(theta), atol=1e-9)
        assert abs(hand[2]) < 1e-12
        np.testing.assert_allclose(from_ikpy(to_ikpy(theta)), theta)
    bounds = np.array([chain.links[i + 1].bounds for i in range(arm.num_joints)])
    np.testing.assert_allclose(bounds[0], [arm.min_joints[0], arm.max_joints[0]])
    np.testing.assert_allclose(bounds[1:, 0], arm.min_joints[1:] - math.pi)
    np.testing.assert_allclose(bounds[1:, 1], arm.max_joints[1:] - math.pi)


def test_ikpy_on_the_three_joint_task_solves_every_target_and_times_every_hand_step():
    """The shipped 3-joint task: every target solved within acura and the stops; the line points
    timed are the hand steps of every line (ceil(length / step_length) each, from the posture the
    line before left)."""
    pytest.importorskip("ikpy")
    from artforms_ros.studies.ik_compare import ikpy_on_task

    cfg = load_config(config_file("seed_3joint_chained.yaml"))
    r = ikpy_on_task(cfg)
    assert r["reached"] == 1.0, r
    assert r["target_ms"] > 0 and r["step_us"] > 0 and r["max_joint_step_deg"] > 0
    arm = PlanarArm.from_config(cfg)
    start = arm.hand(np.radians(cfg["home_posture_deg"]))
    points = 0
    for x, y in cfg["targets"]:
        d = math.hypot(x - start[0], y - start[1])
        points += max(1, math.ceil(d / float(cfg["step_length"])))
        start = np.array([x, y])          # each line starts where the last one's solution put the hand
    assert abs(r["points"] - points) <= len(cfg["targets"]), (r["points"], points)


def test_without_ikpy_the_bench_says_how_to_get_it(monkeypatch):
    from artforms_ros.core.errors import ConfigError
    from artforms_ros.studies.bench import bench_ikpy
    from artforms_ros.studies.ik_compare import IKPY_MISSING, ikpy_chain

    monkeypatch.setitem(sys.modules, "ikpy", None)          # import ikpy raises ImportError
    monkeypatch.setitem(sys.modules, "ikpy.chain", None)
    assert bench_ikpy() == {"ikpy": IKPY_MISSING}
    with pytest.raises(ConfigError, match="pip install ikpy"):
        ikpy_chain(PlanarArm.from_config(load_config(config_file("seed_3joint_chained.yaml"))))
