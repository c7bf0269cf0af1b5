"""Arrival goals in the planner (docs/learning.md, change 15): the model check at a segment's
start, the goal's pull in the postural training, its persistence, and what it does on a user's
arm where the postural step alone leaves the arm in a branch that holds the constraint badly."""

import json
import math

import numpy as np
import pytest

from artforms_ros.core.arm_config import arm_configuration
from artforms_ros.core.arrivals import KEPT, METADATA_KEY, PENDING
from artforms_ros.core.cmac import CMAC
from artforms_ros.core.config import make_config
from artforms_ros.core.errors import MemoryFileError
from artforms_ros.core.planner import ArtformsPlanner, _arrival_search, _route_cost
from artforms_ros.studies.experiment import run_experiment

# a 5-joint arm of the user family (seed 7, u05_a1): its base stop (52.5 deg) holds the arm that
# arrives at target 2 curled, and from there the line to target 3 cannot be followed in the stops
ARM5 = dict(links=[4.4347, 6.0675, 2.7163, 6.0624, 6.4206], min_deg=[52.534, 42.64, 26.204, 40.523, 39.48],
            max_deg=[127.604, 269.71, 242.334, 233.618, 232.869], home_deg=[60.67, 255.631, 161.045, 102.717, 89.698])
TARGETS5 = [[-7.0121, 16.032], [-6.2199, 5.8569], [12.8699, 1.7656], [13.3721, 17.8277], [12.3553, -9.4238],
            [5.4374, 21.5934]]
CURLED = [53.0, 84.0, 57.0, 56.0, 89.0]   # deg: the planner's arrival at target 2 without arrival goals
# a 10-joint arm of the same family (u10_a5): short links at the base; without arrival goals the
# base settles on its stop and the posture stays ~16 deg (density) off a constraint the lines allow
ARM10 = dict(links=[0.3598, 4.9689, 0.3587, 2.9655, 3.765, 5.249, 3.9441, 3.0006, 0.4955, 5.7022],
             min_deg=[18.927, 44.833, 80.348, 78.671, 34.369, 48.947, 41.179, 48.375, 53.018, 24.852],
             max_deg=[178.332, 246.905, 203.507, 227.625, 196.321, 238.121, 198.232, 185.978, 209.654, 191.883],
             home_deg=[85.661, 242.802, 175.672, 102.711, 73.409, 60.692, 78.616, 149.106, 191.637, 123.226])
TARGETS10 = [[7.2558, -3.7962], [-1.8189, -10.0188], [5.3891, -6.7819], [8.1739, 0.4731], [-8.2101, 4.3985],
             [11.9653, 5.4323]]


def _cfg(arm, targets, seed=1, **over):
    v = arm_configuration(arm["links"], arm["min_deg"], arm["max_deg"], arm["home_deg"])
    v.update(targets=targets, seed=seed, draw_at_target=False, **over)
    return make_config(v)


def test_the_rule_turns_arrival_goals_on_and_the_seed_rules_off():
    assert _cfg(ARM5, TARGETS5)["arrival_goals"] is True
    assert make_config({})["arrival_goals"] is False


def test_the_model_check_finds_a_start_posture_from_which_a_line_the_arrival_forbids_can_be_followed():
    pl = ArtformsPlanner(_cfg(ARM5, TARGETS5))
    s, t = np.asarray(TARGETS5[2]), np.asarray(TARGETS5[3])
    th = np.radians(CURLED)
    held, _ = _route_cost(th, pl.arm.arrays, s[0], s[1], t[0], t[1], pl.kv, pl.fp, 10, pl.ws)
    assert not held
    out = np.zeros(5)
    margin = math.radians(3.0 * math.sqrt(3))
    here, best = _arrival_search(th, pl.arm.arrays, s[0], s[1], t[0], t[1], pl.kv, pl.fp, 10, margin, pl.ws, out)
    assert here == np.inf and np.isfinite(best)
    assert np.hypot(*(pl.arm.hand(out) - s)) <= pl.cfg["acura"]
    assert np.all(out >= pl.arm.min_joints - 1e-9) and np.all(out <= pl.arm.max_joints + 1e-9)
    held, dens = _route_cost(out, pl.arm.arrays, s[0], s[1], t[0], t[1], pl.kv, pl.fp, 10, pl.ws)
    assert held and dens == pytest.approx(best)


def test_a_segment_begun_there_learns_the_goal_and_the_segment_ending_there_heads_for_it():
    pl = ArtformsPlanner(_cfg(ARM5, TARGETS5))
    th = np.radians(CURLED)
    s = pl.arm.hand(th)
    pl.begin_segment(s, TARGETS5[3], th)
    assert len(pl.arrivals) == 1 and pl.arrivals.phases == [PENDING]
    assert pl.ws.arrive[0] == 0.0                   # target 3 has no goal
    start = pl.arm.hand(np.radians([90.0, 150.0, 150.0, 150.0, 150.0]))
    pl.begin_segment(start, TARGETS5[2], np.radians([90.0, 150.0, 150.0, 150.0, 150.0]))
    assert pl.ws.arrive[0] == pytest.approx(float(np.hypot(*(np.asarray(TARGETS5[2]) - start))))
    np.testing.assert_array_equal(pl.ws.arrive[1:], pl.arrivals.goal(s))
    # without the posture (a caller that does not give it) nothing is checked, nor with the rule off
    pl2 = ArtformsPlanner(_cfg(ARM5, TARGETS5))
    pl2.begin_segment(s, TARGETS5[3])
    off = ArtformsPlanner(_cfg(ARM5, TARGETS5, arrival_goals=False))
    off.begin_segment(s, TARGETS5[3], th)
    assert len(pl2.arrivals) == 0 and len(off.arrivals) == 0


def test_the_goals_are_saved_with_the_memory_and_a_corrupt_table_is_refused(tmp_path):
    cfg = _cfg(ARM5, TARGETS5)
    pl = ArtformsPlanner(cfg)
    th = np.radians(CURLED)
    pl.begin_segment(pl.arm.hand(th), TARGETS5[3], th)
    path = pl.save_memory(tmp_path / "m.npz", metadata={"source": "test"})
    back = ArtformsPlanner.from_memory(cfg, path)
    assert back.arrivals.phases == [PENDING]
    np.testing.assert_array_equal(back.arrivals.goal(pl.arm.hand(th)), pl.arrivals.goal(pl.arm.hand(th)))
    head = CMAC.read_header(path)
    assert head["metadata"]["source"] == "test" and METADATA_KEY in head["metadata"]
    meta = dict(head["metadata"])
    meta[METADATA_KEY] = {"points": [[0.0, 0.0]], "postures": [[9.0] * 5], "phases": [PENDING], "baselines": [1.0]}
    pl.ltm.save(tmp_path / "bad.npz", metadata=meta)
    with pytest.raises(MemoryFileError, match="bad.npz.*arrival goals"):
        ArtformsPlanner.from_memory(cfg, tmp_path / "bad.npz")
    assert json.dumps(pl.arrivals.to_metadata())   # JSON, as the header is


def test_arrival_goals_bring_a_user_arm_off_its_base_stop_to_the_posture_its_lines_allow():
    """Without arrival goals the 10-joint arm's base settles on its stop and its postural error
    stays ~16 deg although every line allows < 4; with them the arrivals move into the branch the
    model check found, a goal is kept on what the segments cost with it and with it suspended, and
    the error falls below half (measured 7.5 vs 16.4 over the last 120 of 1500 segments). Change
    15 alone: without settling (with it this run seed finds other goals and none is kept: 16.7)."""
    pe = {}
    for on in (False, True):
        res = run_experiment(_cfg(ARM10, TARGETS10, seed=1255746926, arrival_goals=on, arrival_settle=0),
                             segments=1500, plots=False, progress=False)
        tail = res.rows[-120:]
        assert all(r.completed for r in tail)
        pe[on] = float(np.mean([r.postural_error for r in tail]))
        if on:
            assert KEPT in res.planner.arrivals.phases
    assert pe[True] < 0.6 * pe[False]


def test_a_posture_that_is_not_one_is_refused_at_the_segment_start_and_the_table_is_untouched():
    from artforms_ros.core.errors import JointStateError

    pl = ArtformsPlanner(_cfg(ARM5, TARGETS5))
    th = np.radians(CURLED)
    for bad in ([float("nan")] * 5, [1.0, 1.0, 1.0]):
        with pytest.raises(JointStateError):
            pl.begin_segment(pl.arm.hand(th), TARGETS5[3], bad)
    assert len(pl.arrivals.entries) == 0 and pl.ws.arrive[0] == 0.0


# a 10-joint arm of the user family (seed 11, u10_a1): the arrivals come 54 deg RMS per joint away
# from the goals the model check finds (the base on its lower stop), the postural training that
# heads for a goal does not bring them within reach of it, and without settling the postural
# error stays at ~89 against line floors of 0.4-7.5 (docs/learning.md, change 16)
ARM10_SETTLE = dict(links=[0.6949, 3.1217, 2.5818, 4.8889, 2.1122, 3.3122, 2.6873, 2.6556, 2.1011, 0.3808],
                    min_deg=[51.349, 83.814, 53.063, 67.014, 27.691, 65.149, 89.673, 87.844, 73.668, 21.474],
                    max_deg=[136.502, 259.855, 259.62, 233.166, 219.668, 263.072, 231.302, 225.104, 191.74, 256.828],
                    home_deg=[75.81, 125.068, 153.69, 227.17, 210.669, 160.293, 207.583, 193.107, 110.66, 52.83])
TARGETS10_SETTLE = [[3.9023, 6.4308], [9.6188, -5.7948], [12.9253, 8.0876], [3.2529, -6.4214], [7.6657, 4.1198],
                    [10.0644, -5.5633]]


def _settling_planner(**over):
    pl = ArtformsPlanner(_cfg(ARM10_SETTLE, TARGETS10_SETTLE, **over))
    th = pl.home.copy()
    pl.begin_segment(pl.arm.hand(th), TARGETS10_SETTLE[0], th)   # the check makes a goal at the start, PENDING
    return pl, th


def test_the_rule_settles_and_the_seed_rules_do_not():
    assert _cfg(ARM5, TARGETS5)["arrival_settle"] > 0
    assert make_config({})["arrival_settle"] == 0
    pl, _ = _settling_planner(arrival_settle=0)
    assert pl.arrivals.phases == [PENDING] and not pl.settling


def test_a_segment_from_a_goal_not_reached_first_settles_into_it_with_the_hand_held_on_both_paths():
    """The settling steps move the posture into the start's goal by self-motion, the hand kept
    on the start; they are measured (code 16, heuristic steps), not trained, and the planner
    around an external plant (propose / observe, as PRIM) takes the same steps as the fused
    kinematic segment."""
    pl, th = _settling_planner()
    s = pl.arm.hand(th)
    goal = pl.arrivals.goal(s).copy()
    far = float(np.degrees(np.sqrt(np.mean((th - goal) ** 2))))
    assert pl.settling and far > 10.0
    weights = pl.ltm.weights.copy()
    lo, hi = np.radians(pl.cfg["min_joints_deg"]), np.radians(pl.cfg["max_joints_deg"])   # the ratchet may tighten them
    kin, theta = [], th.copy()
    while pl.settling:
        pl.run_kinematic_segment(theta, TARGETS10_SETTLE[0], max_steps=1)
        kin.append(theta.copy())
    kin.pop()   # the step on which the settling ended is the first step toward the target
    assert len(kin) >= 5
    for p in kin:
        assert np.hypot(*(pl.arm.hand(p) - s)) < 0.05 * pl.cfg["acura"]
        assert np.all(p >= lo - 1e-12) and np.all(p <= hi + 1e-12)
    left = float(np.degrees(np.sqrt(np.mean((kin[-1] - goal) ** 2))))
    assert left < 0.5 * far
    codes = dict(kv.split(":") for kv in pl.end_segment(False, segment=0, target_index=0,
                                                        wall_time_s=0.0).failure_codes.split())
    assert int(codes["16"]) == len(kin)
    # nothing of the settling was trained: the LTM changed only by the one step toward the target
    pl2, th2 = _settling_planner()
    pl2.ltm.weights[:] = weights
    ros, theta = [], th2.copy()
    while True:
        prop = pl2.propose(theta, pl2.arm.hand(theta))
        if not prop.settle:
            break
        assert prop.ok and prop.heuristic
        before = pl2.ltm.weights.copy()
        pl2.observe(theta, pl2.arm.hand(theta), prop.command, pl2.arm.hand(prop.command), prop)
        np.testing.assert_array_equal(pl2.ltm.weights, before)
        theta = prop.command.copy()
        ros.append(theta)
    assert len(ros) == len(kin)
    np.testing.assert_allclose(np.array(ros), np.array(kin), atol=1e-12)


def test_settling_ends_when_no_step_comes_nearer_and_after_arrival_settle_steps():
    pl, th = _settling_planner(arrival_settle=3)
    theta, n = th.copy(), 0
    while pl.settling:
        pl.run_kinematic_segment(theta, TARGETS10_SETTLE[0], max_steps=1)
        n += 1
    assert n == 4   # three settling steps, then the first toward the target
    pl, th = _settling_planner()
    goal = pl.arrivals.goal(pl.arm.hand(th))
    pl._settle = th.copy()   # a goal it already is in: nothing to settle
    assert pl._settle_command(th) is None and not pl.settling
    assert goal is not None


def test_settling_into_the_goal_takes_a_user_arm_out_of_the_branch_its_arrivals_are_held_in():
    """On u10_a1's arm (user family, seed 11) the arrival goals alone leave the postural error at
    ~89 (the arrivals never come near the goals); one settling segment brings the arm into the
    branch the goal lies in and the chained task stays there (measured: 88.9 -> 3.3 over the last
    100 of 3000 segments)."""
    pe = {}
    for settle in (0, 200):
        res = run_experiment(_cfg(ARM10_SETTLE, TARGETS10_SETTLE, seed=838425924, arrival_settle=settle),
                             segments=600, plots=False, progress=False)
        tail = res.rows[-120:]
        assert all(r.completed for r in tail)
        pe[settle] = float(np.mean([r.postural_error for r in tail]))
    assert pe[200] < 0.25 * pe[0]
