import math

import numpy as np
import pytest

from artforms_ros.core.config import load_config, make_config
from artforms_ros.core.errors import JointStateError, MemoryFileError, TargetError
from artforms_ros.studies.experiment import run_experiment
from artforms_ros.core.planner import ArtformsPlanner, Proposal
from planner_testing import assert_split_equals_fused, split_segment


@pytest.fixture
def chained(config_dir):
    return load_config(config_dir / "seed_3joint_chained.yaml")


def test_short_chained_run_converges(chained):
    res = run_experiment(chained, segments=80, progress=False)
    rows = res.rows
    assert all(r.completed for r in rows)
    assert sum(r.heuristic_steps for r in rows[-16:]) == 0
    assert sum(r.heuristic_steps for r in rows[:8]) > 0          # it did start from nothing
    first = np.mean([r.postural_error for r in rows[:8]])
    last = np.mean([r.postural_error for r in rows[-16:]])
    assert last < 0.25 * first
    assert np.mean([r.hand_effort for r in rows[-16:]]) < np.mean([r.hand_effort for r in rows[:8]])
    assert 0 < res.summary["memory_vectors"] < 20000


def test_split_propose_observe_equals_fused_loop(chained):
    """The ROS path (propose -> plant -> observe) learns exactly what the fused loop learns."""
    assert_split_equals_fused(ArtformsPlanner(chained), ArtformsPlanner(chained), 12)


def test_metrics_match_hand_computed_values_on_a_scripted_path():
    cfg = make_config({"num_joints": 3, "targets": [[0.0, 25.0]], "general": 64})
    p = ArtformsPlanner(cfg)
    D = np.radians
    thetas = [D([90, 120, 125]), D([91, 121, 124]), D([92.5, 121.5, 122])]
    hands = [p.arm.hand(t) for t in thetas]
    target = np.array([0.0, 25.0])
    p.begin_segment(hands[0], target)
    dirs, heur = [], [True, False]
    for i in range(2):
        d = (target - hands[i]) / np.linalg.norm(target - hands[i])
        dirs.append(d)
        prop = Proposal(command=thetas[i + 1], ok=True, heuristic=heur[i], direction=d)
        p.observe(thetas[i], hands[i], thetas[i + 1], hands[i + 1], prop)
    m = p.end_segment(False, segment=0, target_index=0, wall_time_s=0.0)
    L = float(np.linalg.norm(target - hands[0]))
    deg = np.degrees
    post = sum((deg(t[1]) - deg(t[2])) ** 2 for t in thetas[1:])
    joint = sum(float(np.sum(deg(thetas[i + 1] - thetas[i]) ** 2)) for i in range(2))
    hand = 0.0
    for i in range(2):
        s = hands[i + 1] - hands[i]
        ang = math.acos(np.dot(s, dirs[i]) / np.linalg.norm(s))
        hand += np.linalg.norm(s) * math.sin(ang)          # Fig. 4.12: h = s sin(theta)
    q = np.array([0.04, 0.04] + [math.radians(0.8)] * 3)
    x0 = np.r_[dirs[0], thetas[0]]
    x1 = np.r_[dirs[1], thetas[1]]
    slew = np.sum(np.abs(x1 - x0) / q) / 64 * 100
    assert m.steps == 2 and m.heuristic_steps == 1
    assert m.pathlength == pytest.approx(L)
    assert m.postural_error == pytest.approx(math.sqrt(post / L))
    assert m.joint_effort == pytest.approx(math.sqrt(joint / L))
    assert m.hand_effort == pytest.approx(hand / L)
    assert m.step_size == pytest.approx(2 / L)
    assert m.heuristic_density == pytest.approx(1 / L)
    assert m.slew_rate == pytest.approx(slew)


def test_sequential_reaching_and_practices_run(config_dir):
    cfg = load_config(config_dir / "seed_3joint_sequential.yaml", {"practices": 2})
    res = run_experiment(cfg, segments=24, progress=False)
    assert len(res.rows) == 24 and all(r.completed for r in res.rows)
    assert [r.target_index for r in res.rows[:4]] == [0, 0, 1, 1]


@pytest.mark.parametrize("overrides", [{"teacher": 1}, {"teacher": 2}, {"heuristic_mode": 0},
                                       {"tapered": "tapered"}, {"hashing": "unh"}, {"constraints": 0},
                                       {"noise": 0.05}, {"ratchet": True},
                                       # without the training critic the seed's own rules are needed: the
                                       # end-posture rule and the LTM gain bound rely on it (docs/learning.md)
                                       {"no_adaptive_critic": True, "postural_target": "start",
                                        "agc_max_gain_ltm": 1e9}])
def test_options_run(chained, overrides):
    cfg = make_config({**chained, **overrides})
    res = run_experiment(cfg, segments=16, progress=False)
    assert sum(r.completed for r in res.rows) >= 12


def test_bad_targets_and_postures_are_refused(chained):
    p = ArtformsPlanner(chained)
    with pytest.raises(TargetError, match="finite"):
        p.check_target([float("nan"), 1.0])
    with pytest.raises(TargetError, match="out of reach"):
        p.check_target([100.0, 0.0])
    with pytest.raises(JointStateError, match="3"):
        p.propose(np.zeros(4), np.zeros(2), [0.0, 20.0])
    with pytest.raises(JointStateError, match="finite"):
        p.propose([0.0, float("inf"), 1.0], np.zeros(2), [0.0, 20.0])


def test_nine_joint_arm_uncurls_from_a_folded_start(config_dir):
    """Seed Figs. 4.21-4.23: the folded 9-joint arm reaches every target of its first pass and
    its postural error falls as it uncurls; later passes are curvate."""
    cfg = load_config(config_dir / "seed_9joint_uncurl.yaml")
    res = run_experiment(cfg, segments=40, progress=False)
    rows = res.rows
    assert all(r.completed for r in rows)
    assert rows[0].postural_error > 100
    assert max(r.postural_error for r in rows[-8:]) < 0.3 * rows[0].postural_error
    theta = np.degrees(res.end_postures[-1][1:])
    assert np.all((theta >= 90 - 1e-9) & (theta <= 180 + 1e-9))   # ratchet engaged and held


def test_obstacle_field_moves_the_elbows_clear(config_dir):
    """Seed §5.3/5.5: once the obstacle is on the retina, the K-CMAC bends the posture so the
    links keep clear of it, while every segment still completes."""
    cfg = load_config(config_dir / "seed_4joint_obstacle.yaml", {"obstacle_onset": 160})
    res = run_experiment(cfg, segments=320, progress=False)
    rows = res.rows
    assert all(r.completed for r in rows)
    before, after = rows[120:160], rows[-40:]
    assert all(r.k_adjustments == 0 for r in before)               # nothing on the retina yet
    assert sum(r.contact_steps for r in before) > 0                 # the learned path touches it
    assert sum(r.contact_steps for r in after) == 0
    assert np.mean([r.clearance for r in after]) > np.mean([r.clearance for r in before]) + 0.5
    assert sum(r.k_adjustments for r in rows[160:170]) > 0
    assert sum(r.heuristic_steps for r in after) == 0
    p = res.planner
    k_far = p.local_k(np.radians([-150.0, 0.0, 0.0, 0.0]), [0.0, -1.0])  # a context never visited
    np.testing.assert_allclose(k_far, p.kv, atol=0.02)  # untrained: the configured K, up to hash collisions
    p.clear_obstacles()
    assert p.retina.memory_vectors() == 0 and p.kcmac.memory_vectors() > 0


def test_bad_obstacle_points_are_refused(chained):
    p = ArtformsPlanner(chained)
    with pytest.raises(TargetError, match="finite"):
        p.add_obstacle([float("nan"), 0.0])
    with pytest.raises(TargetError, match="finite"):
        p.touch([0.0, float("inf")])


def test_memory_and_k_field_persist_together(config_dir, tmp_path):
    cfg = load_config(config_dir / "seed_4joint_obstacle.yaml", {"obstacle_onset": 8})
    res = run_experiment(cfg, segments=40, progress=False)
    p = res.planner
    assert p.kcmac.memory_vectors() > 0
    path = p.save_memory(tmp_path / "m.npz")
    assert ArtformsPlanner.memory_file(path, "kfield").is_file()
    q = ArtformsPlanner.from_memory(cfg, path)
    np.testing.assert_array_equal(q.ltm.weights, p.ltm.weights)
    np.testing.assert_array_equal(q.kcmac.weights, p.kcmac.weights)
    other = load_config(config_dir / "seed_3joint_chained.yaml")
    with pytest.raises(MemoryFileError, match="different CMAC"):
        ArtformsPlanner.from_memory(other, path)


def test_a_joint_past_a_tightened_stop_does_not_stall_the_planner(config_dir):
    """A real (dynamic) arm can overshoot a ratchet stop a little; the AGC must not count the
    snap back to the stop as the move's hand step (it would reject every move: code 8)."""
    cfg = load_config(config_dir / "seed_3joint_chained.yaml", {"ratchet": True})
    p = ArtformsPlanner(cfg)
    assert p.arm.update_ratchet(np.radians([90.0, 120.0, 120.0]))
    theta = np.radians([60.0, 84.0, 186.0])          # joints 1 and 2 six degrees past their stops
    hand = p.arm.hand(theta)
    p.begin_segment(hand, [0.0, 30.0])
    prop = p.propose(theta, hand)
    assert prop.ok
    step = np.hypot(*(p.arm.hand(prop.command) - hand))
    assert 0.8 <= step <= 1.2
    assert np.max(np.abs(np.degrees(prop.command - theta))) < 4.0   # a step, not a snap onto the stops


@pytest.mark.parametrize("rule", ["end", "start"])
def test_postural_training_converges_when_the_arm_executes_its_recall(config_dir, rule):
    """A context visited again and again, executing what the LTM recalls there (a converged
    chained run): the seed's rule ('start') integrates eq. 4.7's gradient at the context posture
    on every visit and overshoots the constraint far; the end-posture rule settles on it."""
    from artforms_ros.core.constraints import _residual_sq_sum
    from artforms_ros.core.planner import Proposal

    p = ArtformsPlanner(load_config(config_dir / "seed_4joint_chained.yaml", {"postural_target": rule}))
    th0 = np.radians([80.0, 120.0, 140.0, 130.0])
    h0 = p.arm.hand(th0)
    th1 = th0 + np.linalg.pinv(p.arm.jacobian(th0)) @ np.array([0.0, 1.0])
    start = math.sqrt(_residual_sq_sum(th0, p.kv))
    res = []
    for _ in range(300):
        h1 = p.arm.hand(th1)
        d = (h1 - h0) / np.linalg.norm(h1 - h0)
        p.begin_segment(h0, h0 + 10 * d)
        p.observe(th0, h0, th1, h1, Proposal(command=th1, ok=True, heuristic=False, direction=d))
        th1 = th0 + p.ltm.lookup(np.r_[d, th0])
        res.append(math.sqrt(_residual_sq_sum(th1, p.kv)))
    if rule == "end":
        assert res[-1] < 0.01 * start and max(res[100:]) < 0.05 * start
    else:
        assert max(res) > 3 * start   # the undamped integrator of the seed's rule


def test_escape_round_takes_a_move_when_no_suggestion_fits_the_cone(chained):
    """A cone too narrow for any single suggestion (1 deg, one try): without the escape round the
    step is given up (code 7, no move); with it the widened cone lets a move through (code 13)."""
    from artforms_ros.core.metrics import A_CODES

    counts = {}
    for esc in (0.0, 180.0):
        p = ArtformsPlanner(make_config({**chained, "phi_90_deg": 1.0, "heuristic_tries": 1,
                                         "heuristic_mode": 0, "escape_phi_90_deg": esc}))
        th = p.home.copy()
        p.begin_segment(p.arm.hand(th), chained["targets"][0])
        oks = [p.propose(th, p.arm.hand(th)).ok for _ in range(50)]
        counts[esc] = (sum(oks), int(p.acc[A_CODES + 7]), int(p.acc[A_CODES + 13]))
    assert counts[0.0][2] == 0 and counts[0.0][1] >= 45 and counts[0.0][0] <= 5
    assert counts[180.0][2] >= 40 and counts[180.0][0] >= 45


def test_heuristic_postural_step_leaves_the_hand_direction_alone():
    """The postural part added to heuristic suggestions is projected into the hand's null space."""
    from artforms_ros.core.arm import PlanarArm, _project_null

    rng = np.random.default_rng(3)
    for n in (3, 5, 9):
        arm = PlanarArm(rng.uniform(2, 6, n), np.radians(np.full(n, 10.0)), np.radians(np.full(n, 210.0)))
        th = np.radians(rng.uniform(60, 170, n))
        J = arm.jacobian(th)
        v = rng.normal(size=n)
        w = v.copy()
        _project_null(J, w)
        assert np.allclose(J @ w, 0.0, atol=1e-9)
        assert np.allclose(w, v - np.linalg.pinv(J) @ (J @ v), atol=1e-9)


def test_path_deviation_is_the_largest_distance_from_the_straight_line():
    from artforms_ros.core.metrics import SegmentMetrics, _accumulate_step, new_accumulator, set_segment_line

    acc = new_accumulator()
    set_segment_line(acc, (0.0, 0.0), (2.0, 0.0))
    kv, q = np.ones(2), np.ones(5)
    prev = np.zeros(5)
    th = np.radians([90.0, 150.0, 150.0])
    for sx, sy in ((1.0, 1.0), (1.0, -1.0)):      # up one off the line, back onto it at the target
        _accumulate_step(acc, th, np.zeros(3), sx, sy, 1.0, 0.0, False, kv, np.zeros(5), prev, q, 64)
    m = SegmentMetrics.from_accumulator(acc, segment=0, target_index=0, target=(2.0, 0.0), completed=True,
                                        pathlength=2.0, memory_vectors=0, memory_fraction=0.0, wall_time_s=0.0)
    assert m.path_deviation == pytest.approx(0.5) and m.hand_effort == pytest.approx(1.0)


@pytest.mark.parametrize("noise", [0.05, 0.15])
def test_critic_noise_up_to_15_percent_leaves_learning_unaffected(config_dir, noise):
    """Section 4.8.12: noise of variance <= 15 % of the cone on the critics' dot product; without
    clipping the noisy cosine to [-1, 1], half of all perfect moves were rejected (density ~0.5)."""
    res = run_experiment(load_config(config_dir / "seed_3joint_chained.yaml", {"noise": noise}), segments=300,
                         progress=False, plots=False)
    last = res.rows[-100:]
    assert all(r.completed for r in res.rows)
    assert sum(r.heuristic_steps for r in last) / sum(r.steps for r in last) <= 0.05


def test_reproduce_noise_and_long_run_sections(tmp_path):
    from artforms_ros.studies.reproduce import NOISE_LEVELS, critic_noise, long_runs

    lines = critic_noise(tmp_path, 120)
    rows = [ln for ln in lines if ln.startswith("| ") and "%" in ln.split("|")[1]]
    assert len(rows) == len(NOISE_LEVELS) and rows[0].startswith("| 0% | 120/120")
    lines = long_runs(tmp_path, 200, 100)
    assert sum(ln.startswith("### ") for ln in lines) == 4
    assert sum(ln.startswith("| 0-99 |") for ln in lines) == 4


def test_a_failed_segment_is_followed_by_a_start_from_home(chained):
    """Segments that cannot be finished (2 steps allowed): with home_after_failure each next
    segment starts at home, so the arm never gets further than two steps from it; without it
    the chained run carries on from wherever the arm stopped."""
    away = {}
    for flag in (True, False):
        cfg = make_config({**chained, "max_steps_per_segment": 2, "home_after_failure": flag})
        res = run_experiment(cfg, segments=16, progress=False, plots=False)
        assert not any(r.completed for r in res.rows)
        home = res.planner.home
        away[flag] = max(float(np.abs(p - home).max()) for p in res.end_postures)
    assert away[True] < 0.5 * away[False]


def test_an_experienced_context_has_data_however_small_its_recall(config_dir):
    """A long chain of short links moves its hand a unit step with less joint motion than the
    seed's "no data" size (n * agc_threshold): once the context is experienced its recall is used
    (no code 9, no heuristic); at an unexperienced context a recall that small is still no data."""
    from artforms_ros.core.metrics import A_CODES, CODE_NO_DATA

    cfg = load_config(config_dir / "arm_50joint_chained.yaml")
    results = {}
    for visits in (1, 40):
        p = ArtformsPlanner(cfg)
        th = p.home.copy()
        th[1:] = np.radians(178.0)
        h = p.arm.hand(th)
        d = np.array([-h[1], h[0]]) / np.linalg.norm(h)   # square to the base-hand line
        target = h + 3.0 * d
        move = np.zeros(cfg.n)
        move[0] = 1.0 / np.linalg.norm(h)     # turning the base: a unit hand step along d
        assert np.abs(move).sum() < cfg.n * math.radians(cfg["agc_threshold_deg"])
        x = np.concatenate([d, th])
        for _ in range(visits):
            p.ltm.learn(x, move, eta=1.0)
        p.begin_segment(h, target)
        prop = p.propose(th, h)
        results[visits] = (prop.ok, prop.heuristic, int(p.acc[A_CODES + CODE_NO_DATA]))
    assert results[40] == (True, False, 0)
    assert results[1][2] == 1 and results[1][1]


def test_table_4_1_can_be_regenerated_into_the_same_directory(tmp_path):
    """`artforms reproduce --out DIR` run twice: the second run replaces the playback memories
    the first one wrote instead of stopping at the replacement guard."""
    from artforms_ros.studies.reproduce import table_4_1

    first = table_4_1(tmp_path, 24, resume=4)
    assert (tmp_path / "table4_1" / "3joint_1pass_playback.npz").exists()
    second = table_4_1(tmp_path, 24, resume=4)
    assert [ln.split("|")[1] for ln in first if ln.startswith("| 3 joints")] == \
           [ln.split("|")[1] for ln in second if ln.startswith("| 3 joints")]


def test_a_trusted_recall_cut_short_by_a_stop_may_be_scaled_past_the_ltm_bound(config_dir):
    """The LTM bound (agc_max_gain_ltm) refuses a well-trained recall that needs a large gain, as
    inconsistent. A recall that would be a unit hand step but runs a joint into its stop is short
    because of the stop: the other joints may make the step up (no heuristic, the stopped joint
    stays at its stop). A recall as short without a stop is still refused (code 10)."""
    from artforms_ros.core.metrics import A_CODES, CODE_LTM_AGC_FAILED

    th = np.radians([90.0, 160.0, 165.0])
    results = {}
    for case in ("stop", "no stop"):
        stop = math.degrees(th[1]) if case == "stop" else 210.0
        cfg = load_config(config_dir / "seed_3joint_chained.yaml",
                          {"agc_max_gain_ltm": 1.2, "max_joints_deg": [210.0, stop, 210.0]})
        p = ArtformsPlanner(cfg)
        h = p.arm.hand(th)
        move = np.radians([1.0, 1.0, 0.0])
        step = p.arm.hand(th + move) - h
        move *= (1.0 if case == "stop" else 0.4) / np.linalg.norm(step)   # a unit step / 0.4 of one
        d = step / np.linalg.norm(step)
        x = np.concatenate([d, th])
        for _ in range(40):
            p.ltm.learn(x, move, eta=1.0)
        p.begin_segment(h, h + 4.0 * d)
        prop = p.propose(th, h)
        results[case] = (prop, int(p.acc[A_CODES + CODE_LTM_AGC_FAILED]))
    left = p.arm.hand(th + np.array([move[0] / 0.4, 0.0, 0.0])) - h     # what the stop leaves of the step
    assert np.linalg.norm(left) * 1.2 < cfg["agc_low"] * cfg["step_length"]    # more than the bound restores
    prop, code10 = results["stop"]
    assert prop.ok and not prop.heuristic and code10 == 0
    assert prop.command[1] == pytest.approx(th[1]) and prop.command[0] - th[0] > 1.2 * move[0] / 0.4
    prop, code10 = results["no stop"]
    assert code10 == 1 and prop.heuristic


def test_the_null_space_postural_step_leaves_the_stored_hand_step_alone(config_dir):
    """postural_projection: far from the constraint, the postural training step changes the
    stored move's hand step (J y) much less projected ('nullspace') than the seed's unprojected
    step ('none') does; 'graded' lies between the two."""
    from artforms_ros.core.planner import Proposal

    dev = {}
    for mode in ("none", "nullspace", "graded"):
        p = ArtformsPlanner(load_config(config_dir / "seed_4joint_chained.yaml", {"postural_projection": mode}))
        th0 = np.radians([80.0, 60.0, 170.0, 100.0])          # far from the curvate constraint
        h0 = p.arm.hand(th0)
        th1 = th0 + np.linalg.pinv(p.arm.jacobian(th0)) @ np.array([0.0, 1.0])
        h1 = p.arm.hand(th1)
        d = (h1 - h0) / np.linalg.norm(h1 - h0)
        for _ in range(5):
            p.begin_segment(h0, h0 + 10 * d)
            p.observe(th0, h0, th1, h1, Proposal(command=th1, ok=True, heuristic=False, direction=d))
        y = p.ltm.lookup(np.r_[d, th0])
        dev[mode] = float(np.linalg.norm(p.arm.jacobian(th0) @ y - (h1 - h0)))
    assert dev["nullspace"] < 0.25 * dev["none"]
    assert dev["nullspace"] < dev["graded"] < dev["none"]


def test_aim_point_steers_a_hand_off_the_line_back_onto_it():
    """line_lookahead: a step aims at the point `look` ahead of the hand's foot on the straight
    start-target line, the target once that is nearer; 0 aims at the target (the seed)."""
    from artforms_ros.core.planner import _aim_point

    s, t = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    assert _aim_point(*s, *t, 2.0, 1.5, 0.0) == (10.0, 0.0)            # look 0: the target
    ax, ay = _aim_point(*s, *t, 2.0, 1.5, 3.0)
    assert (ax, ay) == (5.0, 0.0)                                       # on the line, 3 ahead of the foot
    d_aim = np.array([ax - 2.0, ay - 1.5])
    d_tgt = t - np.array([2.0, 1.5])
    assert d_aim[1] / np.linalg.norm(d_aim) < d_tgt[1] / np.linalg.norm(d_tgt) < 0   # turns back harder
    assert _aim_point(*s, *t, 8.5, 0.2, 3.0) == (10.0, 0.0)            # near the end: the target
    assert _aim_point(*s, *t, -4.0, 1.0, 3.0) == (0.0, 0.0)            # behind the start: never behind it
    assert _aim_point(*s, *s, 1.0, 1.0, 3.0) == (0.0, 0.0)             # a zero-length line: the target


# A generated 4-joint arm (the user family's generator, seed 2, u04_a1) whose chained task has one
# line, to target 3, along which the curvate constraint cannot be held (attainable floor 18.2 deg;
# the other five lines 0): a short distal pair and asymmetric stops.
HARD_ARM = {"linkages": [11.1583, 9.8696, 6.0613, 5.0083], "min_joints_deg": [-14.272, 70.295, 87.05, 28.131],
            "max_joints_deg": [188.491, 197.647, 203.996, 239.286], "home_posture_deg": [166.838, 193.598, 175.919, 156.84]}
HARD_TARGETS = [[-6.2239, 25.9591], [27.444, 5.6892], [17.5149, -13.3008], [-11.3656, 19.7366], [24.4502, 1.0697],
                [-3.6843, 8.2187]]


def test_a_line_whose_posture_cannot_be_held_leaves_the_other_targets_clean():
    """With the general rule (postural step in the null space, steps aimed back onto the line):
    the task with the hard line completes every segment, keeps the hand on its lines, and the
    targets whose lines it shares with the task without the hard target keep their postural error
    within 1 deg of that clean task's. (The seed's step on the same seed: the target after the
    hard line at 9.2 deg against 0.6 clean, path deviation 0.09.)"""
    from artforms_ros.core.arm_config import derived_config
    from artforms_ros.studies.experiment import run_experiment

    def last(targets):
        v = derived_config(4, sum(HARD_ARM["linkages"]))
        v.update(HARD_ARM, targets=targets, seed=1, draw_at_target=False)
        return run_experiment(make_config(v), segments=1500, plots=False, progress=False).rows[-300:]

    def pe(rows, t):
        return float(np.mean([r.postural_error for r in rows if r.target_index == t]))

    hard = last(HARD_TARGETS)
    clean = last(HARD_TARGETS[:3] + HARD_TARGETS[4:])        # target 3 left out: 4 becomes 3, 5 becomes 4
    assert all(r.completed for r in hard)
    assert np.mean([r.path_deviation for r in hard]) <= 0.05
    for t_hard, t_clean in ((0, 0), (1, 1), (2, 2), (5, 4)):   # the lines both tasks share
        assert pe(hard, t_hard) <= pe(clean, t_clean) + 1.0, (t_hard, pe(hard, t_hard), pe(clean, t_clean))


def test_bound_null_motion_keeps_the_hand_step_and_bounds_the_posture_part():
    """postural_null_ratio: the part of a stored move that leaves the hand still is scaled to at
    most ratio times the minimum-norm part; the hand's first-order motion J y is unchanged, and a
    move already within the bound is left as it is."""
    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.core.planner import Workspace, _bound_null_motion

    rng = np.random.default_rng(4)
    for n in (3, 5, 9):
        arm = PlanarArm(rng.uniform(0.5, 12.0, n), np.radians([-180.0] * n), np.radians([180.0] * n))
        th = rng.uniform(-2.0, 2.0, n)
        J = arm.jacobian(th)
        rng_part = np.linalg.pinv(J) @ rng.normal(size=2)
        null = (np.eye(n) - np.linalg.pinv(J) @ J) @ rng.normal(size=n)
        null *= 5.0 * np.linalg.norm(rng_part) / np.linalg.norm(null)       # 5x the hand-moving part
        ws = Workspace.allocate(n, 8)
        for ratio in (0.5, 1.0, 2.0):
            y = rng_part + null
            _bound_null_motion(th, arm.links, y, ratio, ws)
            assert np.allclose(J @ y, J @ (rng_part + null), atol=1e-9)
            kept = (np.eye(n) - np.linalg.pinv(J) @ J) @ y
            assert np.linalg.norm(kept) == pytest.approx(ratio * np.linalg.norm(rng_part), rel=1e-6)
        small = rng_part + 0.1 * null
        y = small.copy()
        _bound_null_motion(th, arm.links, y, 1.0, ws)
        assert np.allclose(y, small)


def _trusted_short_recall(n, range_gain):
    """A 9-joint planner whose LTM holds, at one context (trained 40 times: trusted), a move that
    is mostly posture (null-space) motion and moves the hand 0.55 of a unit step in the context's
    direction; returns (planner, theta, the stored move, its null-space part, J, its ltm_step
    status, the command, the failure counts)."""
    from artforms_ros.core.metrics import ACC_SIZE
    from artforms_ros.core.planner import STATUS_OK, _ltm_step

    rng = np.random.default_rng(11)
    links = list(np.round(rng.uniform(1.0, 6.0, n), 3))
    cfg = make_config({"num_joints": n, "linkages": links, "min_joints_deg": [-170.0] * n,
                       "max_joints_deg": [170.0] * n, "home_posture_deg": [10.0] * n, "ratchet": False,
                       "targets": [[5.0, 5.0]], "agc_max_gain_range": range_gain}, source="test")
    p = ArtformsPlanner(cfg)
    th = np.radians(rng.uniform(-60.0, 60.0, n))
    J = p.arm.jacobian(th)
    Jp = np.linalg.pinv(J)
    d = np.array([0.6, 0.8])
    hand_part = Jp @ (0.55 * cfg["step_length"] * d)
    null = (np.eye(n) - Jp @ J) @ rng.normal(size=n)
    null *= 1.5 * np.linalg.norm(hand_part) / np.linalg.norm(null)
    move = hand_part + null
    x = np.concatenate([d, th])
    for _ in range(40):
        p.ltm.learn(x, move, eta=0.5)
    p.ws.xd[:] = x
    cmd = np.zeros(n)
    acc = np.zeros(ACC_SIZE)
    hx, hy = p.arm.hand(th)
    st = _ltm_step(th, hx, hy, d[0], d[1], p.arm.arrays, p.ltm.arrays, p._ac, p.fp, p.ip, p.rng, p.ws, cmd, acc)
    return p, th, p.ltm.lookup(x), J, st == STATUS_OK, cmd, acc


def test_a_trusted_short_recall_is_scaled_on_its_hand_part_alone_with_agc_max_gain_range():
    """agc_max_gain_range: a well-trained recall that needs more gain than agc_max_gain_ltm allows is
    refused (code 10) without the key; with it, the hand-moving part alone is scaled to a unit
    step and the part that leaves the hand still is executed as recalled (not amplified)."""
    from artforms_ros.core.metrics import A_CODES, CODE_LTM_AGC_FAILED
    from artforms_ros.core.planner import F_AGC_MAX_LTM

    n = 9
    p, th, recall, J, ok, cmd, acc = _trusted_short_recall(n, 0.0)
    assert not ok and acc[A_CODES + CODE_LTM_AGC_FAILED] >= 1       # the bound (1.75 for 9 joints) refuses gain 1.8
    p, th, recall, J, ok, cmd, acc = _trusted_short_recall(n, 2.5)
    assert ok and acc[A_CODES + CODE_LTM_AGC_FAILED] == 0
    step = np.hypot(*(p.arm.hand(cmd) - p.arm.hand(th)))
    assert p.cfg["agc_low"] * p.cfg["step_length"] <= step <= p.cfg["agc_high"] * p.cfg["step_length"]
    P = np.eye(n) - np.linalg.pinv(J) @ J
    np.testing.assert_allclose(P @ (cmd - th), P @ recall, atol=1e-9)    # the posture part as recalled
    gain = np.linalg.norm(J @ (cmd - th)) / np.linalg.norm(J @ recall)
    assert p.fp[F_AGC_MAX_LTM] < gain <= 2.5                             # more than the bound
    p, th, recall, J, ok, cmd, acc = _trusted_short_recall(n, 1.7)    # not above the bound: refused
    assert not ok and acc[A_CODES + CODE_LTM_AGC_FAILED] >= 1


def test_note_progress_stalls_after_the_given_steps_and_stays_stalled():
    """stall_steps: a segment is stalled once the hand has not come a tenth of a step nearer the
    target for that many steps, and stays so, also while the hand moves away, until it is nearer
    than ever before; 0 never stalls."""
    from artforms_ros.core.planner import _note_progress, _reset_progress

    prog = np.zeros(2)
    _reset_progress(prog)
    assert not any(_note_progress(prog, d, 1.0, 3) for d in (10.0, 9.0, 8.0, 7.95, 7.99))
    assert _note_progress(prog, 7.96, 1.0, 3)          # third step since 8.0 without 0.1 of progress
    assert _note_progress(prog, 12.0, 1.0, 3)          # a detour away from the target: still stalled
    assert _note_progress(prog, 7.95, 1.0, 3)          # back, but not nearer than 8.0 - 0.1
    assert not _note_progress(prog, 7.5, 1.0, 3)       # nearer than ever: the LTM leads again
    _reset_progress(prog)
    assert not _note_progress(prog, 5.0, 1.0, 3)
    _reset_progress(prog)
    assert not any(_note_progress(prog, 5.0, 1.0, 0) for _ in range(50))


# A generated 5-joint arm (the user family's generator, seed 1, u05_a3: a 2-lu link between a 10-
# and a 17-lu one, stops that let the distal joints curl one way only) and the posture it arrives
# with at the start of its line to target 0: the joints on their upper stops, the line through a
# region that curl cannot reach.
TRAP_ARM = {"linkages": [10.0398, 2.0095, 17.3042, 17.2721, 1.1818],
            "min_joints_deg": [12.413, 58.179, 54.243, 83.388, 66.419],
            "max_joints_deg": [195.17, 231.684, 265.217, 260.51, 185.034],
            "home_posture_deg": [130.333, 219.301, 204.333, 252.856, 128.7]}
TRAP_START_DEG = [189.0, 232.0, 245.0, 230.0, 185.0]
TRAP_TARGET = [-6.3239, 42.086]


def test_a_segment_the_stops_block_completes_by_the_detour_where_the_comparator_completes():
    """stall_steps (the rule: 10): from a posture whose straight line to the target the stops
    block, the planner aiming along the line stalls; after stall_steps steps without progress it
    takes the comparator's move (code 14, counted as heuristic steps) and reaches the target, as
    the DLS comparator does from the same posture. Without the detour it fails every time."""
    from artforms_ros.core.arm_config import derived_config
    from artforms_ros.studies.baseline import DLSController

    rule = derived_config(5)["stall_steps"]
    assert rule > 0
    for seed in (1, 2, 3):
        outcome = {}
        for stall in (0, rule):
            v = derived_config(5, sum(TRAP_ARM["linkages"]))
            v.update(TRAP_ARM, targets=[TRAP_TARGET], seed=seed, stall_steps=stall)
            p = ArtformsPlanner(make_config(v))
            th = np.radians(TRAP_START_DEG)
            p.begin_segment(p.arm.hand(th), TRAP_TARGET)
            done, _ = p.run_kinematic_segment(th, TRAP_TARGET)
            m = p.end_segment(done, segment=0, target_index=0, wall_time_s=0.0)
            outcome[stall] = (done, m)
        assert not outcome[0][0]
        done, m = outcome[rule]
        assert done and "14:" in m.failure_codes and m.heuristic_steps > 0
    cfg = make_config(v)
    ctl = DLSController(p.arm.links, p.arm.min_joints, p.arm.max_joints, step=cfg["step_length"], acura=cfg["acura"],
                        kv=np.asarray(cfg["kv"]), null_gain=cfg["lambda"] / cfg["joint_scale"])
    assert ctl.segment(np.radians(TRAP_START_DEG), np.asarray(TRAP_TARGET), max_steps=300)[0]


# a generated user arm (5 joints, asymmetric stops) whose sixth line passes 3.4 lu from the base:
# following it asks for the base to swing ~150 deg over 20 lu while the posture holds
BASE_ARM = {"linkages": [6.8459, 8.0795, 10.4891, 8.8246, 12.1538],
            "min_joints_deg": [10.454, 71.868, 81.007, 54.587, 68.564],
            "max_joints_deg": [161.993, 234.436, 208.43, 266.992, 267.748],
            "home_posture_deg": [141.819, 105.559, 192.104, 96.32, 267.595]}
BASE_TARGETS = [[32.7592, 13.0709], [4.6187, 18.1833], [17.6616, 23.3232], [24.5346, -25.7602],
                [5.539, -29.0514], [0.6189, 37.0185]]


def test_a_line_past_the_base_is_followed_with_the_line_guard():
    """line_guard (the rule: 2 hand steps): the line to the sixth target passes 3.4 lu from the
    base. Without the guard the LTM's hand leaves it by up to 9 lu on the way past the base, every
    joint ends on a stop and the segment fails on every pass; with it the hand is brought back by
    the posture-optimal step wherever that step can finish the segment, the LTM learns the route,
    and over the last 300 segments every segment completes with no heuristic step and the hand on
    its lines (path deviation <= 0.05). (With the rule's faster posture corrections, change 14,
    the LTM follows that line unguarded too.)"""
    from artforms_ros.core.arm_config import derived_config
    from artforms_ros.studies.experiment import run_experiment

    def last(**over):
        v = derived_config(5, sum(BASE_ARM["linkages"]))
        v.update(BASE_ARM, targets=BASE_TARGETS, seed=1892879597, draw_at_target=False, **over)
        return run_experiment(make_config(v), segments=600, plots=False, progress=False).rows[-300:]

    assert derived_config(5, 36.0)["line_guard"] > 0
    guarded = last()
    assert all(r.completed for r in guarded)
    assert sum(r.heuristic_steps for r in guarded) == 0
    assert np.mean([r.path_deviation for r in guarded]) <= 0.05
    # with posture corrections at the rate of the hand (postural_null_ratio 1, the rule before
    # change 14) the guard is what follows the line: without it the stall detour and the
    # reconfiguration get there, every pass ...
    unguarded = last(line_guard=0.0, postural_null_ratio=1.0)
    assert all(r.heuristic_steps > 0 or not r.completed for r in unguarded if r.target_index == 5)
    # ... while with the rule's ratio (2 on 5 joints) the posture comes back fast enough after the
    # lines before that the LTM follows this one without the guard as well
    assert derived_config(5)["postural_null_ratio"] == 2.0
    free = last(line_guard=0.0)
    assert all(r.completed for r in free) and sum(r.heuristic_steps for r in free if r.target_index == 5) == 0


def test_a_segment_whose_detour_stalls_too_completes_by_reconfiguring():
    """From a posture in which the stops pin the arm short of the target (found on the arm
    above: the base and the two next joints on their stops, the hand 20 lu short), neither the LTM
    nor the stall detour gets nearer; after twice stall_steps steps the planner moves straight in
    joint space to a posture on the target (code 15, heuristic steps) and the segment completes.
    With the reconfiguration out of reach (stall_steps 0: no detour either) it fails."""
    from artforms_ros.core.arm_config import derived_config

    start = np.radians([10.5, 71.9, 81.0, 104.4, 178.0])
    outcome = {}
    for stall in (0, derived_config(5)["stall_steps"]):
        v = derived_config(5, sum(BASE_ARM["linkages"]))
        v.update(BASE_ARM, targets=[BASE_TARGETS[5]], seed=3, stall_steps=stall)
        p = ArtformsPlanner(make_config(v))
        th = start.copy()
        p.begin_segment(p.arm.hand(th), BASE_TARGETS[5])
        done, _ = p.run_kinematic_segment(th, BASE_TARGETS[5])
        outcome[stall] = (done, p.end_segment(done, segment=0, target_index=0, wall_time_s=0.0), th)
    assert not outcome[0][0]
    done, m, th = outcome[v["stall_steps"]]
    assert done and "15:" in m.failure_codes and m.heuristic_steps > 0
    assert np.all(th >= p.arm.min_joints - 1e-12) and np.all(th <= p.arm.max_joints + 1e-12)


def test_stepping_without_a_target_is_a_target_error_not_an_assert():
    """propose / observe / reached without begin_segment() and without a target: TargetError
    (with python -O an assert would have vanished and the kernels read a None)."""
    from artforms_ros.core.paths import config_file

    cfg = load_config(config_file("seed_3joint_chained.yaml"))
    p = ArtformsPlanner(cfg)
    th = p.home.copy()
    h = p.arm.hand(th)
    with pytest.raises(TargetError, match="no target"):
        p.propose(th, h)
    with pytest.raises(TargetError, match="no target"):
        p.reached(h)
    prop = p.propose(th, h, target=(9.0, 22.0))
    with pytest.raises(TargetError, match="no target"):
        p.observe(th, h, prop.command, p.arm.hand(prop.command), prop)
    p.observe(th, h, prop.command, p.arm.hand(prop.command), prop, target=(9.0, 22.0))
    assert p.total_steps == 1


def test_split_propose_observe_equals_fused_loop_with_the_rule():
    """With the configuration rule (lookahead, line guard, stall detour, reconfiguration) the ROS
    path learns, moves and measures exactly what the fused loop does, on the arm whose line passes
    the base (the guard and the detours act there)."""
    from dataclasses import asdict

    from artforms_ros.core.arm_config import derived_config

    v = derived_config(5, sum(BASE_ARM["linkages"]))
    v.update(BASE_ARM, targets=BASE_TARGETS, seed=5)
    cfg = make_config(v)
    a, b = ArtformsPlanner(cfg), ArtformsPlanner(cfg)
    ta, tb = a.home.copy(), b.home.copy()
    heuristic = 0
    for k in range(24):
        tgt = np.array(BASE_TARGETS[k % 6])
        a.begin_segment(a.arm.hand(ta), tgt)
        done, _ = a.run_kinematic_segment(ta, tgt)
        ma = a.end_segment(done, segment=k, target_index=k % 6, wall_time_s=0.0)
        heuristic += ma.heuristic_steps
        tb = split_segment(b, tb, tgt, cfg["max_steps_per_segment"])
        mb = b.end_segment(b.reached(b.arm.hand(tb)), segment=k, target_index=k % 6, wall_time_s=0.0)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_equal(asdict(ma), asdict(mb))   # every metric, hand effort and failure codes too
    assert heuristic > 0
    np.testing.assert_array_equal(a.ltm.weights, b.ltm.weights)
