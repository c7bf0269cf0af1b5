"""servo_sim.plant_config: the plant built from servo_sim's parameters and its warm-up."""

import numpy as np
import pytest

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import load_config
from artforms_ros.core.paths import config_file
from artforms_ros.ros.ros_params import NODE_PARAMS


def _params(**kw):
    p = {q.name: q.default for q in NODE_PARAMS["servo_sim"]}
    p.update(kw)
    return p

@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
def test_the_warm_up_loads_the_command_path_and_touches_nothing_of_the_node(tmp_path, plant):
    """warm_up_plant runs the kernels a joint_command runs (the servo loop until settled) on a
    throw-away plant, from a home on the upper stops too (it steps down there), and leaves the
    feedforward file it was given as it was."""
    from servo_sim import sim as sim_mod
    from servo_sim.plant_config import build_plant, warm_up_plant

    cfg = load_config(config_file("seed_3joint_chained"),
                      overrides={"home_posture_deg": list(load_config(config_file("seed_3joint_chained"))["max_joints_deg"])})
    arm = PlanarArm.from_config(cfg, ratchet=False)
    ff = tmp_path / "feedforward.npz"
    p = _params(plant=plant, feedforward_file=str(ff) if plant == "dynamic" else "")
    node_plant, path = build_plant(cfg, p, arm)
    if path is not None:
        node_plant.sim.save_feedforward(path)
        before = ff.read_bytes()
    warm_up_plant(cfg, p, arm)
    if plant == "dynamic":
        assert sim_mod._servo_loop_until_settled.signatures, "the servo loop was not loaded"
        assert ff.read_bytes() == before
    assert np.allclose(node_plant.q, np.radians(cfg["max_joints_deg"])) and node_plant.time == 0.0
