"""The PRIM stepper without ROS: a kinematic stand-in plant answers each command with a posture
and a hand position; settle, timeout, training only on commanded motion, segment bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from artforms_ros.core.config import load_config
from artforms_ros.core.planner import ArtformsPlanner
from artforms_ros.core.stepper import Mode, PendingKind, Stepper, StepperSettings, follows_command


class Sink:
    def __init__(self):
        self.sent, self.ended, self.reached, self.abandoned, self.stale, self.move_timeouts = [], [], [], [], [], []

    def send(self, cmd):
        self.sent.append(np.array(cmd))

    def segment_ended(self, m, completed):
        self.ended.append((m, completed))

    def segment_reached(self, segment):
        self.reached.append(segment)

    def segment_abandoned(self, segment, steps):
        self.abandoned.append((segment, steps))

    def hand_stale(self, count):
        self.stale.append(count)

    def move_timed_out(self, timeout):
        self.move_timeouts.append(timeout)


@pytest.fixture()
def rig(config_dir):
    cfg = load_config(config_dir / "seed_3joint_chained.yaml")
    pl = ArtformsPlanner(cfg)
    sink = Sink()
    st = Stepper(pl, sink, StepperSettings(step_timeout=1.0))
    clock = {"t": 0.0}

    def measure(theta):
        """The plant reports the hand, then the posture (SERVO's order)."""
        clock["t"] += 0.01
        st.on_hand(pl.arm.hand(theta), clock["t"])
        st.on_joint_states(np.array(theta), np.zeros(len(theta)), clock["t"])

    def execute(n=10_000):
        """The plant does exactly what it is told, until the stepper stops sending."""
        for _ in range(n):
            if st.pending is None:
                return
            measure(pl.arm.clamp(st.pending.cmd))

    return st, pl, sink, measure, execute, clock


def test_follows_command():
    t0, cmd = np.array([0.0, 1.0]), np.array([0.1, 0.9])
    assert follows_command(t0, cmd, np.array([0.05, 0.95]), margin=0.001)          # part way
    assert follows_command(t0, cmd, t0, margin=0.001)                                # blocked
    assert follows_command(t0, cmd, np.array([0.14, 0.9]), margin=0.001)            # overshoot < half a step
    assert not follows_command(t0, cmd, np.array([0.3, 0.9]), margin=0.001)         # far past the command
    assert not follows_command(t0, cmd, np.array([0.05, 1.2]), margin=0.001)        # the wrong way


def test_segment_reached_through_a_plant_then_next_target_ends_it(rig):
    st, pl, sink, measure, execute, _ = rig
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, 0.02, tag=1.0)
    assert st.mode is Mode.STEPPING and st.pending is not None and st.pending.kind is PendingKind.STEP
    execute()
    assert st.mode is Mode.REACHED and sink.reached == [0]
    assert st.counts["steps"] == pl.total_steps > 0 and st.counts["untrained_moves"] == 0
    assert sink.ended == []
    st.on_target(np.array([-9.0, 22.0]), 1, 1.0, tag=2.0)
    (m, completed), = sink.ended
    assert completed and m.segment == 0 and m.target_index == 0 and m.steps == st.counts["steps"]
    assert st.seg_index == 1 and st.target_tag == 2.0 and st.latest_target()[1] == 2.0


def test_a_segment_reported_reached_stays_completed_when_the_hand_drifts(rig):
    """TASK is told "reached" once; a later (lagging or disturbed) hand sample away from the target
    must not turn that segment into a failed one in metrics.csv."""
    st, pl, sink, measure, execute, clock = rig
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, 0.02)
    execute()
    assert sink.reached == [0]
    clock["t"] += 0.01
    st.on_hand(np.array([0.0, 5.0]), clock["t"])           # far from the target
    st.on_target(np.array([-9.0, 22.0]), 1, clock["t"] + 0.01)
    (m, completed), = sink.ended
    assert completed and m.completed


def test_motion_not_commanded_is_not_trained(rig):
    st, pl, sink, measure, execute, _ = rig
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, 0.02)
    pend = st.pending
    forged = pend.theta0 + np.radians([20.0, -15.0, 10.0])      # somewhere the command never went
    measure(forged)
    assert st.counts["untrained_moves"] == 1 and pl.total_steps == 0
    assert st.pending is not None and st.pending is not pend     # PRIM steps on from the measured posture
    execute()
    assert st.mode is Mode.REACHED and pl.total_steps > 0


def test_step_timeout_and_stale_hand_use_kinematics(rig):
    st, pl, sink, measure, execute, clock = rig
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, clock["t"])
    sent = len(sink.sent)
    st.tick(clock["t"] + 0.5)                     # not settled, not timed out: still waiting
    assert len(sink.sent) == sent
    st.tick(clock["t"] + 2.0)                     # timed out (and the hand is stale): step anyway
    assert st.counts["step_timeouts"] == 1 and sink.stale and len(sink.sent) == sent + 1


def test_abandoned_after_max_steps(rig):
    st, pl, sink, measure, execute, _ = rig
    from artforms_ros.core.config import make_config

    pl.cfg = make_config({**pl.cfg, "max_steps_per_segment": 3})
    measure(pl.home)
    st.on_target(np.array([-20.0, 5.0]), 0, 0.02)
    execute()
    assert st.mode is Mode.ABANDONED and sink.abandoned == [(0, st.seg_steps)] and st.seg_steps >= 3
    assert st.counts["abandoned_segments"] == 1


def test_move_to_settles_or_times_out_and_a_target_waits(rig):
    st, pl, sink, measure, execute, clock = rig
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, clock["t"])
    execute()
    done = []
    st.move_to(pl.home, clock["t"], 5.0, done.append)
    assert st.mode is Mode.MOVING and len(sink.ended) == 1 and not st.seg_active
    st.on_target(np.array([-9.0, 22.0]), 1, clock["t"])    # arrives during the move: begins after it
    measure(pl.home)
    assert done == [True] and st.mode is Mode.STEPPING and np.allclose(st.seg_start_theta, pl.home)
    execute()
    done2 = []
    st.move_to(pl.home + math.radians(5.0), clock["t"], 0.5, done2.append)
    st.tick(clock["t"] + 1.0)                                # never measured: times out
    assert done2 == [False] and sink.move_timeouts == [0.5] and st.mode is Mode.IDLE


def test_target_before_any_posture_waits_for_joint_states(rig):
    st, pl, sink, measure, execute, _ = rig
    st.on_target(np.array([9.0, 22.0]), 0, 0.0, tag=7.0)
    assert st.mode is Mode.IDLE and st.latest_target()[1] == 7.0 and not sink.sent
    measure(pl.home)
    assert st.mode is Mode.STEPPING and len(sink.sent) == 1


def test_kv_schedule_sets_k_per_segment(rig):
    from artforms_ros.core.config import make_config

    st, pl, sink, measure, execute, clock = rig
    pl.cfg = make_config({**pl.cfg, "kv_schedule": [[1, 3.0, 4.0]]})   # from segment 1 on K = (3, 4)
    k0 = pl.kv.copy()
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, clock["t"])
    assert np.allclose(pl.kv, k0)
    execute()
    st.on_target(np.array([-9.0, 22.0]), 1, clock["t"])
    assert st.seg_index == 1 and np.allclose(pl.kv, [3.0, 4.0])


def test_a_hand_that_passed_the_target_mid_step_completes_the_segment_as_task_judged_it(rig):
    """TASK judges "reached" on every hand sample; a sample within acura in the middle of a step
    (the arm passing through) makes TASK send the next target while that step is in flight. PRIM
    must count the segment completed too, or metrics.csv and task.json disagree."""
    st, pl, sink, measure, execute, clock = rig
    measure(pl.home)
    target = np.array([9.0, 22.0])
    st.on_target(target, 0, 0.02)
    assert st.pending is not None and not sink.reached
    clock["t"] += 0.005
    st.on_hand(target + np.array([0.3, 0.0]), clock["t"])        # mid-step, within acura (1 lu)
    st.on_target(np.array([-9.0, 22.0]), 1, clock["t"] + 0.001)   # TASK moved on
    execute()                                                      # the step in flight ends away from it
    (m, completed), = sink.ended[:1]
    assert completed and m.completed and m.segment == 0


def test_a_segment_cut_short_without_the_hand_near_the_target_is_not_completed(rig):
    st, pl, sink, measure, execute, clock = rig
    measure(pl.home)
    st.on_target(np.array([9.0, 22.0]), 0, 0.02)
    clock["t"] += 0.005
    st.on_hand(np.array([9.0, 22.0]) + np.array([3.0, 0.0]), clock["t"])   # 3 lu away: not within acura
    st.on_target(np.array([-9.0, 22.0]), 1, clock["t"] + 0.001)
    execute()
    (m, completed), = sink.ended[:1]
    assert not completed and not m.completed


def test_settling_steps_through_a_plant_are_measured_and_not_counted_against_max_steps():
    """A segment that settles into its start's arrival goal (arrival_settle) first does so through
    the plant, the hand held on the start; those steps are the segment's steps (code 16, heuristic)
    but not its max_steps_per_segment: a budget the settling alone would use up still leaves the
    segment its steps toward the target."""
    from artforms_ros.core.arm_config import arm_configuration
    from artforms_ros.core.config import make_config

    links, lo, hi = [4.4347, 6.0675, 2.7163, 6.0624, 6.4206], [52.534, 42.64, 26.204, 40.523, 39.48], \
        [127.604, 269.71, 242.334, 233.618, 232.869]
    v = arm_configuration(links, lo, hi, [60.67, 255.631, 161.045, 102.717, 89.698])
    target = [13.3721, 17.8277]
    v.update(targets=[target], seed=1, max_steps_per_segment=4)
    pl = ArtformsPlanner(make_config(v))
    sink = Sink()
    st = Stepper(pl, sink, StepperSettings(step_timeout=1.0))
    t = {"now": 0.0}
    curled = np.radians([53.0, 84.0, 57.0, 56.0, 89.0])   # from here the line to the target needs another start
    start = pl.arm.hand(curled)

    def measure(theta):
        t["now"] += 0.01
        st.on_hand(pl.arm.hand(theta), t["now"])
        st.on_joint_states(np.array(theta), np.zeros(5), t["now"])

    measure(curled)
    st.on_target(np.array(target), 0, t["now"])
    assert pl.settling
    held = []
    for _ in range(400):
        if st.pending is None:
            break
        if pl.settling:
            held.append(float(np.hypot(*(pl.arm.hand(st.pending.cmd) - start))))
        measure(pl.arm.clamp(st.pending.cmd))
    assert len(held) > 4 and max(held) < 0.05 * pl.cfg["acura"]
    st.on_target(np.array(TARGET_AWAY), 1, t["now"] + 1.0)
    (m, _), = sink.ended
    codes = dict(kv.split(":") for kv in m.failure_codes.split())
    settled = int(codes["16"])
    assert settled >= 4 and m.heuristic_steps >= settled
    assert m.steps - settled >= 1 and sink.abandoned and sink.abandoned[0][1] == 4   # 4 steps toward the target


TARGET_AWAY = [-7.0121, 16.032]
