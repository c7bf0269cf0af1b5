"""An off-the-shelf IK library beside the planner and the DLS comparator: ikpy (PyPI) on the same
arm and the same targets, for `artforms bench`.

ikpy solves a target by numerical optimisation (scipy's L-BFGS-B on the hand's position error,
bounded by the joint stops) from a start posture; it knows no path and no posture constraint.
It is timed two ways on a configuration's task (its targets in order, each from the posture the
last one left, the arm starting at home):

* **per target**: one solve straight to the target (what an IK call in a pick-and-place loop does);
* **per step**: the straight line to each target cut into the planner's hand steps
  (``step_length`` lu, the last one shorter) and each point solved warm-started from the one
  before (what following the line with it costs), with the largest joint change between two
  consecutive solutions (an optimiser is free to jump between postures that put the hand on the
  same point; the planner and DLS move the joints a step at a time).

The chain: the seed's planar convention (``core/arm.py``: 180 deg is straight for every joint
after the base) as ikpy's URDF links: joint 1 at the origin turning about z by theta_1, joint
i > 1 one link further along x turning by theta_i - 180 deg, the hand one link on; the stops
likewise shifted. ``ikpy_chain`` and the two conversions are tested against ``PlanarArm.hand``.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.errors import ConfigError

__all__ = ["IKPY_MISSING", "ikpy_chain", "to_ikpy", "from_ikpy", "ikpy_on_task"]

#: what the bench reports when ikpy is not installed
IKPY_MISSING = "not installed: pip install ikpy (scripts/setup.sh installs it)"


def _ikpy():
    try:
        from ikpy.chain import Chain
        from ikpy.link import OriginLink, URDFLink
    except ImportError as e:
        raise ConfigError(f"ikpy is {IKPY_MISSING} ({e})") from None
    return Chain, OriginLink, URDFLink


def ikpy_chain(arm: PlanarArm):
    """The arm as an ikpy Chain (origin link, one revolute z joint per joint, the hand as a fixed
    last link), the stops as its joints' bounds. ConfigError when ikpy is missing."""
    Chain, OriginLink, URDFLink = _ikpy()
    links: list[Any] = [OriginLink()]
    along = 0.0
    for i in range(arm.num_joints):
        shift = 0.0 if i == 0 else math.pi
        links.append(URDFLink(name=f"joint_{i + 1}", origin_translation=[along, 0.0, 0.0],
                              origin_orientation=[0.0, 0.0, 0.0], rotation=[0.0, 0.0, 1.0],
                              bounds=(float(arm.min_joints[i]) - shift, float(arm.max_joints[i]) - shift)))
        along = float(arm.links[i])
    links.append(URDFLink(name="hand", origin_translation=[along, 0.0, 0.0], origin_orientation=[0.0, 0.0, 0.0],
                          rotation=None, joint_type="fixed"))
    return Chain(links, active_links_mask=[False] + [True] * arm.num_joints + [False], name="planar_arm")


def to_ikpy(theta: np.ndarray) -> np.ndarray:
    """A planner posture (rad) as ikpy's joint vector (the origin's and the hand's entries 0)."""
    q = np.asarray(theta, dtype=np.float64).copy()
    q[1:] -= math.pi
    return np.concatenate(([0.0], q, [0.0]))


def from_ikpy(q: np.ndarray) -> np.ndarray:
    """ikpy's joint vector as a planner posture (rad)."""
    theta = np.asarray(q[1:-1], dtype=np.float64).copy()
    theta[1:] += math.pi
    return theta


def ikpy_on_task(cfg) -> dict[str, Any]:
    """ikpy on ``cfg``'s arm and targets (see the module docstring): median ms per target solve,
    median us per line point, the share of targets solved within ``acura`` and inside the stops,
    the largest joint change between consecutive line points (deg), the points timed."""
    import ikpy

    arm = PlanarArm.from_config(cfg)
    chain = ikpy_chain(arm)
    targets = np.asarray(cfg["targets"], dtype=np.float64).reshape(-1, 2)
    if not len(targets):
        raise ConfigError("the configuration has no targets to solve")
    home = np.radians(np.asarray(cfg["home_posture_deg"], dtype=np.float64))
    step = float(cfg["step_length"]) if "step_length" in cfg else 1.0
    acura = float(cfg["acura"])

    def solve(x: float, y: float, start: np.ndarray) -> np.ndarray:
        return from_ikpy(chain.inverse_kinematics([x, y, 0.0], initial_position=to_ikpy(start)))

    def ok(theta: np.ndarray, x: float, y: float) -> bool:
        h = arm.hand(theta)
        inside = bool(np.all(theta >= arm.min_joints - 1e-9) and np.all(theta <= arm.max_joints + 1e-9))
        return inside and math.hypot(h[0] - x, h[1] - y) <= acura

    per_target, reached = [], 0
    theta = home.copy()
    for x, y in targets:
        t0 = time.perf_counter()
        sol = solve(x, y, theta)
        per_target.append(time.perf_counter() - t0)
        reached += ok(sol, x, y)
        theta = sol
    per_step, jump = [], 0.0
    theta = home.copy()
    for x, y in targets:
        start = arm.hand(theta)
        dist = math.hypot(x - start[0], y - start[1])
        for k in range(1, max(1, math.ceil(dist / step)) + 1):
            f = min(1.0, k * step / dist) if dist > 0 else 1.0
            t0 = time.perf_counter()
            sol = solve(start[0] + f * (x - start[0]), start[1] + f * (y - start[1]), theta)
            per_step.append(time.perf_counter() - t0)
            jump = max(jump, float(np.max(np.abs(sol - theta))))
            theta = sol
    return {"target_ms": 1e3 * statistics.median(per_target), "step_us": 1e6 * statistics.median(per_step),
            "reached": reached / len(targets), "max_joint_step_deg": math.degrees(jump),
            "points": float(len(per_step)), "version": ikpy.__version__ if hasattr(ikpy, "__version__") else "?"}
