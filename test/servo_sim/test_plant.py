"""servo_sim.plant: the Plant protocol, and the dynamic plant on a long light chain (9 joints)."""

import math

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import load_config
from artforms_ros.core.paths import config_file
from artforms_ros.ros.ros_params import NODE_PARAMS
from servo_sim.plant import DynamicPlant, KinematicPlant, Plant


def _params(**kw):
    p = {q.name: q.default for q in NODE_PARAMS["servo_sim"]}
    p.update(kw)
    return p


def _dynamic(cfg, **kw):
    from servo_sim.plant_config import make_simulator

    p = _params(**kw)
    return DynamicPlant(make_simulator(cfg, p), 0.0, bool(p["gain_schedule"]), float(p["max_joint_velocity"]))


def test_both_plants_implement_the_protocol_and_a_partial_object_does_not():
    cfg = load_config(config_file("seed_3joint_chained"))
    arm = PlanarArm(np.asarray(cfg["linkages"]), np.radians(cfg["min_joints_deg"]), np.radians(cfg["max_joints_deg"]))
    kin = KinematicPlant(arm, np.radians(cfg["home_posture_deg"]))
    assert isinstance(kin, Plant) and isinstance(_dynamic(cfg), Plant)
    assert kin.last_duration == 0.0 and kin.max_velocity == 0.0

    class Partial:
        kind = "partial"

        def command(self, q):
            return q

    assert not isinstance(Partial(), Plant)


def test_large_commands_on_the_9_joint_arm_track_without_flailing():
    """Saturated torques are scaled as a vector: a joint-by-joint clip turned the coupled PD's
    torque and the 9-joint chain flailed (measured: 29 deg from the desired path on these 20
    random 50-deg commands; scaled: below 1 deg)."""
    cfg = load_config(config_file("seed_9joint_uncurl"))
    lo, hi = np.radians(cfg["min_joints_deg"]), np.radians(cfg["max_joints_deg"])
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(20):
        plant = _dynamic(cfg, feedforward=False, feedforward_learning=False)
        q0 = rng.uniform(lo + 0.3, hi - 0.3)
        plant.sim.reset(q0)
        plant.command(np.clip(q0 + np.radians(rng.uniform(-50.0, 50.0, 9)), lo, hi))
        log = plant.sim.advance(plant.last_duration + 2.0, log=True)
        worst = max(worst, math.degrees(float(np.max(np.abs(log["q"] - log["q_des"])))))
        assert np.all(np.abs(log["tau"]) <= plant.sim.config.dynamics.torque_limits * (1 + 1e-12))
    assert worst < 5.0, f"the arm left the desired path by {worst:.1f} deg"


@pytest.mark.parametrize("kind", ["dynamic", "kinematic"])
def test_9_joint_uncurl_segments_complete_in_process(kind):
    """The planner on the servo's plant, stepped as servo_sim (event-driven) and PRIM do: every
    one of the first 16 segments of the 9-joint configuration is reached (the dynamic arm reached
    2 of 12 before the torque scaling)."""
    from artforms_ros.core.planner import ArtformsPlanner

    cfg = load_config(config_file("seed_9joint_uncurl"))
    p = _params()
    if kind == "dynamic":
        plant = _dynamic(cfg)
    else:
        arm = PlanarArm(np.asarray(cfg["linkages"]), np.radians(cfg["min_joints_deg"]),
                        np.radians(cfg["max_joints_deg"]))
        plant = KinematicPlant(arm, np.radians(cfg["home_posture_deg"]))
    pl = ArtformsPlanner(cfg)
    tol, vtol, rest = math.radians(p["settle_tolerance_deg"]), p["settle_velocity"], math.radians(p["rest_tolerance_deg"])
    reached = 0
    for s in range(16):
        tgt = cfg["targets"][s % len(cfg["targets"])]
        q, _, _, hand = plant.state()
        pl.begin_segment(hand, tgt)
        for _ in range(cfg["max_steps_per_segment"]):
            q, _, _, hand = plant.state()
            if pl.reached(hand):
                reached += 1
                break
            prop = pl.propose(q, hand)
            if prop.ok:
                plant.command(prop.command)
                plant.run_until_settled(tol, vtol, plant.last_duration + p["settle_timeout"], rest, p["rest_time"])
                q1, _, _, hand1 = plant.state()
                pl.observe(q, hand, q1, hand1, prop)
    assert reached == 16


