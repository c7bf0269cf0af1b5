"""A configuration for any planar arm: the general rule and `artforms config`.

The rule (:func:`derived_config`) gives the planner parameters of an n-joint arm from n alone;
the generated suites of ``artforms robustness`` are run with it, so its figures are what a
user's arm gets. :func:`arm_configuration` adds the arm itself (links, stops, home, the joint
mapping of a robot whose zero is straight), :func:`draw_targets` draws reachable chained
targets for a first run, and :func:`write_arm_config` writes the whole, commented, as a file
that ``artforms experiment --config`` and ``artforms run --config`` take unchanged.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import yaml

from artforms_ros.core.arm import PlanarArm
from artforms_ros.core.config import SCHEMA_BY_NAME, make_config
from artforms_ros.core.constraints import line_points
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.paths import write_text_atomic
from artforms_ros.core.planner import ltm_gain_bound


SEED_REACH = 36.0    # lu: the shipped arms' reach, at which the seed's unit step and 1-lu target radius apply
LOOKAHEAD_STEPS = 3.0  # the rule's line_lookahead, in hand steps
NULL_RATIO = 2.0       # the rule's postural_null_ratio, at most: posture-only motion twice the hand-moving motion
STALL_STEPS = 10       # the rule's stall_steps: steps without progress before the planner detours
GUARD_STEPS = 2.0      # the rule's line_guard, in hand steps: farther off the line than this, the step detours back
DETOUR_DAMPING = 0.1   # the rule's detour_damping: the detour is the posture-optimal step
RANGE_GAIN = 2.5       # the rule's agc_max_gain_range: a trusted recall of 0.4 of a unit hand step is still a move
SETTLE_STEPS = 200     # the rule's arrival_settle: self-motion steps into a start's unreached arrival goal, at most
#: the rule's keys that rank the posture under the hand (docs/learning.md, "The primary task first")
PRIMARY_TASK_KEYS = ("postural_projection", "line_lookahead", "postural_null_ratio", "stall_steps", "line_guard",
                     "detour_damping", "agc_max_gain_range", "arrival_goals", "arrival_settle", "line_vias")


def null_ratio(n: int) -> float:
    """The rule's ``postural_null_ratio`` for n joints: the LTM gain bound
    (``planner.ltm_gain_bound``, max(1.5, 1 + 6 / (n - 1))) capped at NULL_RATIO: 2 up to 7
    joints, 1.75 at 9, 1.5 from 13 on. The null-space part of a stored move is trained back with
    it, as an amplified recall's is, and a chain of more joints has more null-space directions to
    wobble in: on the user family (seed 7) a ratio of 2 took the posture back after a line that
    forced it off within the next lines on 3- to 10-joint arms where 1 did not, and raised the
    slew rate of 14-joint arms above its bound, where 1.5 did not (docs/learning.md, change 14)."""
    return round(min(NULL_RATIO, ltm_gain_bound(n)), 4)


def derived_config(n: int, reach: float | None = None) -> dict[str, Any]:
    """The general rule: the planner parameters of an n-joint arm, from n only (the shipped
    configurations are close to it): C = 64 up to 4 joints, 128 beyond; memory
    M = max(20000, 5000 n); the critics' outer cone 90 deg up to 4 joints, 135 beyond; the
    ratchet from 6 joints; 300 steps per segment up to 6 joints, 600 beyond; the hand-direction
    codon q_h 0.04 up to 4 joints and 0.03 beyond (with C 128 and q_h 0.04 one receptive field
    spans 5.12 units of direction cosine, so moves for opposite hand directions share ~60 % of
    their cells; 0.03 brings that to ~48 %, docs/robustness.md); everything else the schema
    defaults (q_j 0.8 deg, eta 0.5, lambda 0.5, K = 1, Berkinblitt synergy, unit hand step,
    target radius 1 lu). The primary task first: the postural training step projected into the
    hand's null space (``postural_projection: nullspace``) and each step aimed back onto the line
    LOOKAHEAD_STEPS steps ahead (``line_lookahead``), the posture-only part of a stored move at most
    :func:`null_ratio` times its hand-moving part (``postural_null_ratio``), a detour by the comparator's
    step after STALL_STEPS steps without progress (``stall_steps``), and a hand farther than
    GUARD_STEPS hand steps off the line brought back by the posture-optimal step with damping
    DETOUR_DAMPING where that step can finish the segment (``line_guard``, ``detour_damping``), and
    a trusted recall that the LTM gain bound refuses scaled on its hand-moving part alone
    up to RANGE_GAIN (``agc_max_gain_range``), arrival goals for the start postures a line needs
    (``arrival_goals``), into which a segment first settles by self-motion, at most SETTLE_STEPS
    steps, while its arrivals have not reached them (``arrival_settle``), and a via beside a line
    whose segments stall, through which they go where the straight line cannot be followed
    (``line_vias``; docs/learning.md, "The primary task first").
    Given the arm's ``reach`` the hand step, the target radius, the lookahead and the guard scale with it
    (``step_length`` = ``acura`` = reach / SEED_REACH: 1 lu on the seed's 36-lu arms), so an arm of
    another size or drawn in other units takes the same number of steps along a line."""
    step = 1.0 if reach is None else round(float(reach) / SEED_REACH, 4)
    out: dict[str, Any] = {"num_joints": n, "general": 64 if n <= 4 else 128, "memsize": max(20000, 5000 * n),
                           "phi_90_deg": 90.0 if n <= 4 else 135.0, "ratchet": n >= 6,
                           "max_steps_per_segment": 300 if n <= 6 else 600,
                           "quantization_hand": 0.04 if n <= 4 else 0.03, "quantization_joint_deg": 0.8,
                           "kv": [1.0] * (n - 1), "constraints": 5, "restart_mode": 1,
                           "postural_projection": "nullspace", "line_lookahead": round(LOOKAHEAD_STEPS * step, 4),
                           "postural_null_ratio": null_ratio(n), "stall_steps": STALL_STEPS,
                           "line_guard": round(GUARD_STEPS * step, 4), "detour_damping": DETOUR_DAMPING,
                           "agc_max_gain_range": RANGE_GAIN, "arrival_goals": True,
                           "arrival_settle": SETTLE_STEPS, "line_vias": True}
    if reach is not None:
        out["step_length"] = out["acura"] = step
    return out


def rule_home_deg(n: int, min_deg: Sequence[float], max_deg: Sequence[float]) -> list[float]:
    """The rule's home when none is given: base 90 deg and every other joint
    max(150, 180 - 120 / (n - 1)) deg (the curvate arm, turning the chain by at most 120 deg so
    the hand starts away from the base), clipped into the stops."""
    bend = max(150.0, 180.0 - 120.0 / (n - 1))
    home = np.clip([90.0] + [bend] * (n - 1), min_deg, max_deg)
    return [round(float(v), 3) for v in home]


def _vector(name: str, value: Sequence[float] | None, n: int, default: float | None = None) -> list[float]:
    if value is None:
        if default is None:
            raise ConfigError(f"{name} is needed")
        return [float(default)] * n
    v = [float(x) for x in value]
    if len(v) != n:
        raise ConfigError(f"{name} has {len(v)} values for {n} links; give one per joint, base first")
    if not all(math.isfinite(x) for x in v):
        raise ConfigError(f"{name} must be finite numbers, got {v}")
    return v


def arm_configuration(links: Sequence[float], min_deg: Sequence[float] | None = None,
                      max_deg: Sequence[float] | None = None, home_deg: Sequence[float] | None = None, *,
                      offsets_deg: Sequence[float] | None = None,
                      directions: Sequence[float] | None = None) -> dict[str, Any]:
    """The configuration values of an arm: the rule for its joint count plus the arm (planner
    degrees: 180 is straight). Stops default to [10, 210] deg, the home to
    :func:`rule_home_deg`. Raises ConfigError naming what to fix (lengths, a home outside the
    stops, ...); the result is checked by the schema (``make_config``)."""
    ln = [float(v) for v in links]
    n = len(ln)
    if n < 2:
        raise ConfigError(f"an arm needs at least 2 links, got {n}")
    bad_links = [i for i, v in enumerate(ln) if not (math.isfinite(v) and v > 0.0)]
    if bad_links:
        # before anything is derived from the reach (a NaN link would surface as a derived key's error)
        raise ConfigError(f"link length(s) {bad_links} (0 = base) must be finite and > 0 lu, got "
                          f"{[ln[i] for i in bad_links]}")
    lo = _vector("min_joints_deg", min_deg, n, 10.0)
    hi = _vector("max_joints_deg", max_deg, n, 210.0)
    bad = [i for i in range(n) if lo[i] >= hi[i]]
    if bad:
        raise ConfigError(f"joint(s) {bad} (0 = base): the lower stop must be below the upper one, got "
                          f"min {[lo[i] for i in bad]} max {[hi[i] for i in bad]} deg")
    home = rule_home_deg(n, lo, hi) if home_deg is None else _vector("home_posture_deg", home_deg, n)
    outside = [i for i in range(n) if not lo[i] <= home[i] <= hi[i]]
    if outside:
        raise ConfigError(f"the home posture lies outside the stops at joint(s) {outside} (0 = base): home "
                          f"{[home[i] for i in outside]}, stops {[(lo[i], hi[i]) for i in outside]} deg; angles are "
                          "the planner's (180 = straight): for a robot whose zero is straight give --offsets-deg "
                          "and --directions, and the home and stops in planner degrees")
    values = derived_config(n, sum(ln))
    values.update({"linkages": ln, "min_joints_deg": lo, "max_joints_deg": hi, "home_posture_deg": home})
    if offsets_deg is not None:
        values["joint_offsets_deg"] = _vector("joint_offsets_deg", offsets_deg, n)
    if directions is not None:
        values["joint_directions"] = _vector("joint_directions", directions, n)
    make_config(values, source="artforms config")   # the schema's checks, with its messages
    return values


LINE_SPACING = 1.0          # lu between the checked points of a line
MIN_HOP = 0.2               # consecutive targets at least this fraction of the reach apart
TARGET_RADIUS = (0.25, 0.92)  # targets between these fractions of the reach from the base


def draw_targets(arm: PlanarArm, home: np.ndarray, k: int, rng: np.random.Generator,
                 tries: int = 400) -> list[np.ndarray] | None:
    """``k`` chained targets as a user would set them: each the hand of a random posture within
    the stops (``arm.reach_limits``: the ratchet's when it is on), TARGET_RADIUS of the reach
    from the base, MIN_HOP of the reach from the one before, and every point of every line
    (home to the first, the last back to the first included, LINE_SPACING apart) reachable within
    the stops. Nothing else is asked of them. None when ``tries * k`` draws did not find them."""
    rlo, rhi = arm.reach_limits()
    reach = arm.reach
    pts: list[np.ndarray] = []
    prev = arm.hand(home)
    for _ in range(tries * k):
        if len(pts) == k:
            break
        p = arm.hand(rng.uniform(rlo, rhi))
        r = float(np.hypot(*p))
        if not TARGET_RADIUS[0] * reach <= r <= TARGET_RADIUS[1] * reach or np.hypot(*(p - prev)) < MIN_HOP * reach:
            continue
        closing = len(pts) == k - 1
        if closing and np.hypot(*(p - pts[0])) < MIN_HOP * reach:
            continue
        line = line_points(prev, p, LINE_SPACING)
        if closing:
            line = np.concatenate([line, line_points(p, pts[0], LINE_SPACING)])
        if not np.all(arm.reachable_many(line)):
            continue
        pts.append(p)
        prev = p
    return pts if len(pts) == k else None


def _comment(name: str) -> str:
    p = SCHEMA_BY_NAME[name]
    unit = f" [{p.unit}]" if p.unit else ""
    return f"{p.description}{unit}"


def _yaml_item(key: str, value: Any) -> str:
    dumped = yaml.safe_dump({key: value}, default_flow_style=True, width=10**6, sort_keys=False).strip()
    return dumped[1:-1] if dumped.startswith("{") else dumped


def render_yaml(values: dict[str, Any], header: Sequence[str] = ()) -> str:
    """The configuration as YAML under ``artforms:``, each key with its schema description as a
    comment above it; every other parameter of the schema follows commented out at its default
    (uncomment to change it), so the file documents the whole configuration."""
    from artforms_ros.core.config import SCHEMA

    lines = [f"# {h}" if h else "#" for h in header]
    lines.append("artforms:")
    for key, value in values.items():
        lines += [f"  # {chunk}" for chunk in textwrap.wrap(_comment(key), 94, break_on_hyphens=False)]
        lines.append(f"  {_yaml_item(key, value)}")
    rest = [p for p in SCHEMA if p.name not in values and p.length is None]
    if rest:
        lines += ["", "  # --- every other parameter, at its default (`artforms params` documents each) ---"]
        for p in rest:
            lines += [f"  # {chunk}" for chunk in textwrap.wrap(_comment(p.name), 94, break_on_hyphens=False)]
            lines.append(f"  # {_yaml_item(p.name, p.default)}")
    return "\n".join(lines) + "\n"


def write_arm_config(out: Path, values: dict[str, Any], *, targets: int = 0, seed: int = 0,
                     joint_names: Sequence[str] | None = None) -> list[Path]:
    """Write ``out`` (the configuration), with ``targets`` > 0 a target file beside it
    (``<stem>.tgt``, referenced by ``target_file_name``), and with ``joint_names`` a ROS
    parameter file for the nodes (``<stem>_ros_params.yaml``: config_file and joint_names for
    every node). Returns the paths written."""
    out = Path(out)
    values = dict(values)
    n = int(values["num_joints"])
    written: list[Path] = []
    header = [f"A {n}-joint planar arm, written by `artforms config`: the arm as given, the planner parameters",
              "from the general rule for its joint count (artforms_ros/core/arm_config.py, docs/robustness.md).",
              "Angles are the planner's: 180 deg is straight, equal angles below 180 the curvate arm.",
              "Run it: artforms experiment --config " + out.name + "   or   artforms run --config " + out.name]
    if targets > 0:
        arm = PlanarArm(np.asarray(values["linkages"]), np.radians(values["min_joints_deg"]),
                        np.radians(values["max_joints_deg"]), ratchet=bool(values["ratchet"]))
        pts = draw_targets(arm, np.radians(values["home_posture_deg"]), targets, np.random.default_rng(seed))
        if pts is None:
            raise ConfigError(f"could not place {targets} chained targets whose lines stay reachable within the "
                              "stops; widen the stops or ask for fewer targets")
        tgt = out.with_suffix(".tgt")
        write_text_atomic(tgt, f"# {targets} chained targets (x y, lu) for {out.name}: hands of random postures "
                          f"within the stops, every line reachable (artforms config, seed {seed})\n"
                          + "".join(f"{x:.4f} {y:.4f}\n" for x, y in pts))
        values["target_file_name"] = tgt.name
        values["draw_at_target"] = True
        written.append(tgt)
    write_text_atomic(out, render_yaml(values, header))
    written.insert(0, out)
    if joint_names:
        names = [str(s) for s in joint_names]
        if len(names) != n or len(set(names)) != n or not all(names):
            raise ConfigError(f"give {n} distinct joint names, base first; got {names}")
        ros = out.with_name(out.stem + "_ros_params.yaml")
        write_text_atomic(ros, "# ROS parameters for every node of the hierarchy (--ros-args --params-file "
                          f"{ros.name})\n" + yaml.safe_dump({"/**": {"ros__parameters": {
                              "config_file": str(out.resolve()), "joint_names": names}}}, sort_keys=False))
        written.append(ros)
    return written
