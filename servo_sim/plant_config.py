"""The servo plant built from the configuration and servo_sim's parameters, beside plant.py:
the dynamic arm's rigid-body and controller configurations (defaults that scale with the arm),
its simulator, and :func:`build_plant`, which picks the kinematic or the dynamic plant and
loads a saved feedforward, and :func:`warm_up_plant`, which loads the plant's numba kernels
before the node reports it is up. ROS-free: the node hands it its validated parameters."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.errors import ConfigError, MemoryFileError
from servo_sim.plant import DynamicPlant, KinematicPlant, Plant

__all__ = ["FRICTION_RATE", "TORQUE_ACCEL", "dynamics_config", "controller_config", "make_simulator", "build_plant",
           "warm_up_plant"]

FRICTION_RATE = 0.5           # /s: default viscous friction = this x M_jj(home)
TORQUE_ACCEL = 300.0          # rad/s^2: default torque limit = this x M_jj(home) + gravity torque


def _per_joint(name: str, values: Sequence[float], n: int, default: np.ndarray, positive: bool = True) -> np.ndarray:
    if len(values) == 0:
        return default
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.shape[0] == 1:
        arr = np.full(n, arr[0])
    if arr.shape[0] != n:
        raise ConfigError(f"parameter '{name}' must hold 1 or {n} values (num_joints = {n}), got {len(values)}")
    if not np.all(np.isfinite(arr)) or (np.any(arr <= 0) if positive else np.any(arr < 0)):
        raise ConfigError(f"parameter '{name}' must hold finite values {'> 0' if positive else '>= 0'}, "
                          f"got {list(values)}")
    return arr


def dynamics_config(cfg: Mapping[str, Any], p: Mapping[str, Any]):
    """The :class:`~servo_sim.dynamics.ArmDynamicsConfig` of the configured arm.

    Defaults scale with the arm, so any configuration gets a well-behaved servo: link masses
    ``mass_per_length`` x length; viscous friction ``FRICTION_RATE`` (0.5 /s) x M_jj at the home
    posture (a 2-s velocity time constant per joint); torque limits ``TORQUE_ACCEL`` (300 rad/s^2)
    x M_jj(home) plus the largest gravity torque the joint can see (g x sum over the links it
    carries of mass x farthest lever) -- about 30 x the peak acceleration of a planner step of a
    few degrees over ``step_time``."""
    from servo_sim.dynamics import ArmDynamicsConfig, dyn_params, _mass_bias

    links = np.asarray(cfg["linkages"], dtype=np.float64)
    n = links.shape[0]
    lo, hi = np.radians(cfg["min_joints_deg"]), np.radians(cfg["max_joints_deg"])
    masses = _per_joint("link_masses", p["link_masses"], n, float(p["mass_per_length"]) * links)
    g = float(p["gravity"])
    base = ArmDynamicsConfig(links=links, masses=masses, link_model=p["link_model"], gravity=g,
                             min_joints=lo, max_joints=hi)
    home = np.clip(np.radians(cfg["home_posture_deg"]), lo, hi)
    dp = dyn_params(base)
    M, h, cs = np.zeros((n, n)), np.zeros(n), np.zeros((4, n))
    _mass_bias(home, np.zeros(n), dp.K, dp.inertia, dp.grav, dp.friction, M, h, cs)
    mjj = np.diag(M).copy()
    r = links / 2.0 if p["link_model"] == "rod" else links
    grav_t = np.array([abs(g) * sum(masses[i] * (links[j:i].sum() + r[i]) for i in range(j, n)) for j in range(n)])
    friction = _per_joint("friction", p["friction"], n, FRICTION_RATE * mjj, positive=False)
    torque = _per_joint("torque_limits", p["torque_limits"], n, TORQUE_ACCEL * mjj + grav_t)
    return ArmDynamicsConfig(links=links, masses=masses, link_model=p["link_model"], friction=friction,
                             torque_limits=torque, gravity=g, min_joints=lo, max_joints=hi)


def controller_config(p: Mapping[str, Any], n: int):
    from servo_sim.controller import ControllerConfig

    kp, kd = list(p["kp"]), list(p["kd"])
    if bool(kp) != bool(kd):
        raise ConfigError("parameters 'kp' and 'kd' must be given together (or both left empty to use bandwidth_hz)")
    quant = list(p["feedforward_quantization"]) or None
    try:
        return ControllerConfig(
            kp=_per_joint("kp", kp, n, None, positive=False) if kp else None,
            kd=_per_joint("kd", kd, n, None, positive=False) if kd else None,
            bandwidth_hz=float(p["bandwidth_hz"]), damping=float(p["damping"]), gain_mode=p["gain_mode"],
            feedforward=bool(p["feedforward"]), learning=bool(p["feedforward_learning"]),
            eta=float(p["feedforward_eta"]), training=p["feedforward_training"],
            cmac_generalization=int(p["feedforward_generalization"]),
            cmac_memory_size=int(p["feedforward_memory_size"]), cmac_quantization=quant,
            step_time=float(p["step_time"]))
    except ConfigError as e:
        raise ConfigError(f"servo controller parameters: {e}") from None


def make_simulator(cfg: Mapping[str, Any], p: Mapping[str, Any], link_radius: float = 0.0):
    """ServoSimulator for the configured arm at its home posture (clamped to the stops)."""
    from servo_sim.sim import ServoConfig, ServoSimulator

    dyn = dynamics_config(cfg, p)
    ctrl = controller_config(p, dyn.num_joints)
    try:
        ctrl.cmac_config(dyn.num_joints)
    except ConfigError as e:
        raise ConfigError(f"parameter 'feedforward_quantization': {e}") from None
    home = np.clip(np.radians(cfg["home_posture_deg"]), dyn.min_joints, dyn.max_joints)
    return ServoSimulator(ServoConfig(dynamics=dyn, controller=ctrl, dt=1e-3, initial_joints=home,
                                      link_radius=link_radius))


def build_plant(cfg: Mapping[str, Any], p: Mapping[str, Any], arm: PlanarArm) -> tuple[Plant, Path | None]:
    """The plant servo_sim's parameters ``p`` ask for (``plant``: kinematic | dynamic) at the
    configuration's home posture, and the dynamic plant's feedforward file (None: not persisted),
    loaded when it exists (MemoryFileError with what to do when it cannot be used)."""
    home = np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64))
    rate_limit = math.radians(p["rate_limit_deg"])
    if p["plant"] == "kinematic":
        return KinematicPlant(arm, home, rate_limit), None
    plant = DynamicPlant(make_simulator(cfg, p, float(p["link_radius"])), rate_limit, bool(p["gain_schedule"]),
                         float(p["max_joint_velocity"]))
    if not p["feedforward_file"]:
        return plant, None
    path = Path(p["feedforward_file"])
    if path.is_file():
        try:
            plant.sim.load_feedforward(path)
        except MemoryFileError as e:
            raise MemoryFileError(f"feedforward_file {path} cannot be used: {e}. Move it away (or set "
                                  f"feedforward_file:='') to start with an empty feedforward") from None
    return plant, path


def warm_up_plant(cfg: Mapping[str, Any], p: Mapping[str, Any], arm: PlanarArm) -> None:
    """Run one short command on a throw-away plant of the configured kind (no feedforward file,
    nothing saved) so its numba kernels are loaded -- compiled, or read from their cache -- before
    the node publishes its first joint_states. Without it the first joint_command of a fresh
    install waits for the compilation (tens of seconds for the dynamic arm on a loaded machine)
    and a driver check or PRIM's step timeout sees a driver that does not answer."""
    plant, _ = build_plant(cfg, {**p, "feedforward_file": ""}, arm)
    q0 = np.array(plant.q, dtype=np.float64)
    lo, hi = np.asarray(arm.min_joints, dtype=np.float64), np.asarray(arm.max_joints, dtype=np.float64)
    step = math.radians(1.0)
    target = np.where(q0 + step <= hi, q0 + step, q0 - step)
    far = float(np.sum(np.asarray(cfg["linkages"], dtype=np.float64)))
    plant.set_obstacles([(3.0 * far, 3.0 * far, 0.1 * far)])   # the contact path, nowhere near the arm
    plant.command(np.clip(target, lo, hi))
    plant.run_until_settled(math.radians(float(p["settle_tolerance_deg"])), float(p["settle_velocity"]),
                            min(0.05, float(plant.last_duration)), math.radians(float(p["rest_tolerance_deg"])),
                            float(p["rest_time"]))
    plant.advance(0.002)
    plant.hold()
    plant.state()
    plant.contacts(float(p["link_radius"]))
