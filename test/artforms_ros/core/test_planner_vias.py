"""Line vias in the planner (docs/learning.md, change 17): the search on the arm's model, a line
that no posture within the stops follows taken through a via and learned there, the ROS path the
same as the fused loop, and the vias kept in a memory file."""

import numpy as np
import pytest

from artforms_ros.core.arm_config import arm_configuration
from artforms_ros.core.config import make_config
from artforms_ros.core.metrics import CODE_DETOUR, CODE_RECONFIGURE
from artforms_ros.core.planner import (VIA_FOUND, VIA_NOT_NEEDED, VIA_OFFSETS, ArtformsPlanner, _route, _via_search)
from artforms_ros.core.vias import KEPT, METADATA_KEY
from artforms_ros.studies.experiment import run_experiment
from planner_testing import assert_split_equals_fused

# a 5-joint arm of the user family (seed 17, u05_a6): a 0.64-lu base link, stops that hold the
# arm off the line from target 0 to target 1 in every posture it arrives at target 0 in (the DLS
# comparator fails that segment)
ARM5 = dict(links=[0.6437, 17.3398, 16.9998, 3.9504, 5.8396], min_deg=[48.298, 34.603, 26.67, 83.545, 22.238],
            max_deg=[150.015, 211.294, 187.37, 233.414, 244.011], home_deg=[127.375, 34.78, 114.115, 230.108, 145.496])
TARGETS5 = [[-13.3624, -30.0479], [5.2955, 18.3248], [26.4913, -6.5648], [-7.6899, -23.6283], [29.4742, -11.6999],
            [19.0281, 17.1299]]
HARD = 1   # the target of the line no posture follows


def _cfg(seed=887871618, **over):
    v = arm_configuration(ARM5["links"], ARM5["min_deg"], ARM5["max_deg"], ARM5["home_deg"])
    v.update(targets=TARGETS5, seed=seed, draw_at_target=False, **over)
    return make_config(v)


def _stalls(rows, target):
    """Stall detours and reconfigurations of the rows' segments to ``target``."""
    return sum(int(c.split(":")[1]) for r in rows if r.target_index == target for c in r.failure_codes.split()
               if int(c.split(":")[0]) in (CODE_DETOUR, CODE_RECONFIGURE))


def test_the_rule_turns_line_vias_on_and_the_seed_rules_off():
    assert _cfg()["line_vias"] is True
    assert make_config({})["line_vias"] is False


def test_the_via_search_finds_a_point_beside_a_line_the_arrival_cannot_follow_and_not_where_it_can():
    res = run_experiment(_cfg(line_vias=False), segments=60, plots=False, progress=False)
    pl = res.planner
    k = max(i for i, r in enumerate(res.rows) if r.target_index == HARD)
    th = res.end_postures[k - 1]
    s, t = pl.arm.hand(th), np.asarray(TARGETS5[HARD])
    stall = int(pl.cfg["stall_steps"])
    assert not _route(th.copy(), pl.arm.arrays, s[0], s[1], t[0], t[1], pl.cfg["acura"], pl.kv, pl.fp, stall, pl.ws, True)[0]
    out = np.zeros(3)
    corner = pl._via_corner()
    assert _via_search(th, pl.arm.arrays, s[0], s[1], t[0], t[1], corner, pl.kv, pl.fp, stall, 1e300, pl.ws,
                       out) == VIA_FOUND
    v, off = out[:2], out[2]
    assert 0.0 < off <= max(VIA_OFFSETS)
    u = (t - s) / np.hypot(*(t - s))
    w = v - s
    assert abs(float(u[0] * w[1] - u[1] * w[0])) / np.hypot(*(t - s)) == pytest.approx(off)   # that far off the line
    leg = th.copy()
    assert _route(leg, pl.arm.arrays, s[0], s[1], v[0], v[1], corner, pl.kv, pl.fp, stall, pl.ws, True)[0]
    assert _route(leg, pl.arm.arrays, v[0], v[1], t[0], t[1], pl.cfg["acura"], pl.kv, pl.fp, stall, pl.ws, True)[0]
    # nothing nearer the line than the smallest offset: none looked for
    assert _via_search(th, pl.arm.arrays, s[0], s[1], t[0], t[1], corner, pl.kv, pl.fp, stall, VIA_OFFSETS[0],
                       pl.ws, out) != VIA_FOUND
    # the line back from the hard target to target 0 is followed from where the arm arrives: no via needed
    k = max(i for i, r in enumerate(res.rows) if r.target_index == HARD + 1)
    th = res.end_postures[k - 1]
    s, t = pl.arm.hand(th), np.asarray(TARGETS5[HARD + 1])
    assert _via_search(th, pl.arm.arrays, s[0], s[1], t[0], t[1], corner, pl.kv, pl.fp, stall, 1e300, pl.ws,
                       out) == VIA_NOT_NEEDED


def test_a_line_no_posture_follows_goes_through_a_learned_via_and_stops_stalling():
    segments = 1200
    off = run_experiment(_cfg(line_vias=False), segments=segments, plots=False, progress=False)
    on = run_experiment(_cfg(), segments=segments, plots=False, progress=False)
    last_off, last_on = off.rows[-300:], on.rows[-300:]
    assert all(r.completed for r in last_off) and all(r.completed for r in last_on)
    # without a via the hard line stalls, detours and reconfigures on every pass
    assert _stalls(last_off, HARD) >= 20 * 50
    # with it the LTM takes the two legs: next to no stall on any line in the last 300 segments
    stalls_off = sum(_stalls(last_off, t) for t in range(len(TARGETS5)))
    assert sum(_stalls(last_on, t) for t in range(len(TARGETS5))) <= 0.01 * stalls_off
    heur_on = sum(r.heuristic_steps for r in last_on)
    assert heur_on <= 0.01 * sum(r.heuristic_steps for r in last_off)
    ents = [e for e in on.planner.vias.entries if e.phase == KEPT]
    assert len(ents) == 1 and np.hypot(*(ents[0].target - TARGETS5[HARD])) < 1e-6
    # the hand leaves the line by the via's offset, and the other lines are not bent
    dev = {t: np.mean([r.path_deviation for r in last_on if r.target_index == t]) for t in range(6)}
    assert dev[HARD] <= ents[0].offset + 0.05
    assert max(d for t, d in dev.items() if t != HARD) <= 0.06


def test_the_ros_path_takes_the_via_as_the_fused_loop_does(tmp_path):
    cfg = _cfg()
    fused, split = ArtformsPlanner(cfg), ArtformsPlanner(cfg)
    used = []
    assert_split_equals_fused(fused, split, 240, posture=True, each=lambda p: used.append(len(p.vias)))
    assert max(used) >= 1   # a via was taken on the way
    assert [e.phase for e in fused.vias.entries] == [e.phase for e in split.vias.entries]
    # the vias are kept in the memory file and taken by a planner loaded from it
    path = fused.save_memory(tmp_path / "memory.npz")
    back = ArtformsPlanner.from_memory(cfg, path)
    kept = fused.vias.to_metadata()
    assert back.vias.to_metadata()["vias"] == kept["vias"]
    from artforms_ros.core.cmac import CMAC
    assert CMAC.read_header(path)["metadata"][METADATA_KEY]["vias"] == kept["vias"]
