"""core.run_dir: an output directory that holds a run is continued, replaced or refused (artforms run
and artforms experiment alike); the directories a refused run made are removed again."""

from dataclasses import fields

import pytest

from artforms_ros.core.errors import OutputDirError
from artforms_ros.core.metrics import MetricsWriter, SegmentMetrics
from artforms_ros.core.run_dir import missing_dirs, prepare_out_dir, remove_empty


def _row():
    return SegmentMetrics(**{f.name: True if f.name == "completed" else "" if f.name == "failure_codes" else 0
                             for f in fields(SegmentMetrics)})


def test_output_dir_with_a_run_is_refused_unless_resume_or_force(tmp_path):

    out = tmp_path / "out"
    out.mkdir()
    assert prepare_out_dir(out, resume=False, force=False) == ""          # empty: a fresh run
    row = _row()
    with MetricsWriter(out / "metrics.csv") as w:
        w.write(row)
        w.write(row)
    (out / "task.json").write_text("{}")
    (out / "logs").mkdir()
    with pytest.raises(OutputDirError, match=r"holds a run \(2 segments in metrics.csv, task.json\); pass --resume"):
        prepare_out_dir(out, resume=False, force=False)
    assert prepare_out_dir(out, resume=True, force=False) == "2 segments in metrics.csv, task.json"
    assert (out / "metrics.csv").is_file()
    assert prepare_out_dir(out, resume=False, force=True) == ""
    assert not (out / "metrics.csv").exists() and not (out / "task.json").exists() and not (out / "logs").exists()
    with MetricsWriter(out / "metrics.csv") as w:
        w.write(row)
    with pytest.raises(OutputDirError, match="contradict"):
        prepare_out_dir(out, resume=True, force=True)


def test_missing_dirs_are_removed_again_when_still_empty(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    made = missing_dirs(deep)
    assert made == [deep, deep.parent, deep.parent.parent]
    deep.mkdir(parents=True)
    (tmp_path / "a" / "keep.txt").write_text("x")
    remove_empty(made)
    assert not (tmp_path / "a" / "b").exists() and (tmp_path / "a" / "keep.txt").is_file()


def test_run_json_keeps_every_bag_of_the_directory_and_goes_with_force(tmp_path):
    """record_run: a fresh run starts the list of bags, a resumed one appends its own (None when
    not recorded), an unreadable manifest is replaced; run.json alone is not a run (a run that
    stopped at start-up leaves it and the next may take the directory); --force removes it."""
    from artforms_ros.core.run_dir import RUN_MANIFEST, prepare_out_dir, read_run_manifest, record_run

    out = tmp_path / "run"
    record_run(out, {"config": "a.yaml"}, tmp_path / "b1")
    assert prepare_out_dir(out, resume=False, force=False) == ""          # only run.json: a fresh directory
    record_run(out, {"config": "a.yaml"}, None)
    assert read_run_manifest(out) == {"config": "a.yaml", "bags": [str(tmp_path / "b1"), None]}
    (out / RUN_MANIFEST).write_text("{not json")
    with pytest.raises(OutputDirError, match="does not read"):
        read_run_manifest(out)
    record_run(out, {"config": "b.yaml"}, tmp_path / "b3")
    assert read_run_manifest(out)["bags"] == [str(tmp_path / "b3")]
    (out / "metrics.csv").write_text("segment\n")
    prepare_out_dir(out, resume=False, force=True)
    assert not (out / RUN_MANIFEST).exists() and not (out / "metrics.csv").exists()


def test_force_removes_every_memory_a_planner_keeps_beside_its_ltm(tmp_path):
    """A stale forward model or inhibitor left by --force would be loaded into the next run."""
    from artforms_ros.core.paths import MEMORY_SIDECARS, beside_memory

    out = tmp_path / "out"
    out.mkdir()
    files = [out / "memory.npz"] + [beside_memory(out / "memory.npz", tag) for tag in MEMORY_SIDECARS]
    assert {f.name for f in files} >= {"memory.forward.npz", "memory.confidence.npz", "memory.inhibitor.npz"}
    for f in files:
        f.write_bytes(b"x")
    assert prepare_out_dir(out, resume=False, force=True) == ""
    assert not any(f.exists() for f in files)
    with pytest.raises(ValueError, match="unknown memory"):
        beside_memory(out / "memory.npz", "retina")
