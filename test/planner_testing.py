"""Helpers of the planner's tests: a segment the ROS way (propose, plant, observe) to hold against
the fused loop, and the checks every memory kept beside the LTM file shares (the same arrays after
a reload; a truncated file refused by name)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from artforms_ros.core.errors import MemoryFileError
from artforms_ros.core.planner import ArtformsPlanner


def split_segment(planner: ArtformsPlanner, theta: np.ndarray, target, max_steps: int, plant=None,
                  posture: bool = False) -> np.ndarray:
    """One segment the ROS way (begin_segment, then propose -> kinematic plant -> observe until the
    target is reached or max_steps); returns the posture at its end. ``plant`` (a PlanarArm; default
    the planner's own ``planner.arm``) is the world: the planner is given its hands, never its links.
    With ``posture`` the segment is begun with its start posture (as the PRIM stepper begins it:
    the arrival goals and line vias see it)."""
    plant = planner.arm if plant is None else plant
    planner.begin_segment(plant.hand(theta), target, theta.copy() if posture else None)
    for _ in range(max_steps):
        h = plant.hand(theta)
        if planner.reached(h):
            break
        p = planner.propose(theta, h)
        if not p.ok:
            continue
        t1 = plant.clamp(p.command)
        planner.observe(theta, h, t1, plant.hand(t1), p)
        theta = t1
    return theta


def assert_split_equals_fused(fused: ArtformsPlanner, split: ArtformsPlanner, segments: int, plant=None,
                              each=None, posture: bool = False) -> None:
    """Chained round the configuration's targets for ``segments`` segments, ``fused`` by
    run_kinematic_segment and ``split`` by :func:`split_segment`, from the same home: after every
    segment the same posture and the same metrics accumulator (``each(fused)`` is called then);
    at the end the same LTM. With ``posture`` both begin each segment with its start posture and
    end it (end_segment), as the experiment loop and the PRIM stepper do."""
    cfg = fused.cfg
    ta, tb = fused.home.copy(), split.home.copy()
    for k in range(segments):
        tgt = np.array(cfg["targets"][k % len(cfg["targets"])])
        fused.begin_segment(fused.arm.hand(ta), tgt, ta.copy() if posture else None)
        fused.run_kinematic_segment(ta, tgt)
        tb = split_segment(split, tb, tgt, cfg["max_steps_per_segment"], plant, posture=posture)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(fused.acc, split.acc)
        if posture:
            for p, th in ((fused, ta), (split, tb)):
                p.end_segment(bool(p.reached(p.arm.hand(th))), segment=k, target_index=k % len(cfg["targets"]),
                              wall_time_s=0.0)
        if each is not None:
            each(fused)
    assert_same_cmacs([(fused.ltm, split.ltm)])


def assert_same_cmacs(pairs) -> None:
    """Each (a, b) of ``pairs`` holds the same weights, counts and bitmap."""
    for a, b in pairs:
        np.testing.assert_array_equal(a.weights, b.weights)
        np.testing.assert_array_equal(a.counts, b.counts)
        np.testing.assert_array_equal(a.bitmap, b.bitmap)


def assert_truncated_files_refused(cfg, memory_path: Path, files) -> None:
    """Loading ``memory_path`` with ``cfg`` while any one of ``files`` (kept beside it) is cut in
    half raises MemoryFileError naming that file and saying what to do; each file is put back."""
    for bad in files:
        good = bad.read_bytes()
        bad.write_bytes(good[: len(good) // 2])
        try:
            with pytest.raises(MemoryFileError, match=bad.name) as e:
                ArtformsPlanner.from_memory(cfg, memory_path)
            assert "restore it from a backup or delete it" in str(e.value)
        finally:
            bad.write_bytes(good)
