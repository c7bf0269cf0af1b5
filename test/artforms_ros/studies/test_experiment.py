"""studies.experiment and `artforms experiment`: an output directory holding a trained memory is
refused unless --resume (memory loaded, metrics appended, segments numbered on) or --force; the
summary as a short table, the JSON behind --json, nothing but the file list with --quiet."""

import json

from artforms_ros.cli.main import main
from artforms_ros.core.cmac import CMAC
from artforms_ros.core.metrics import read_metric_rows


def _run(tmp_path, capsys, *args):
    rc = main(["experiment", "--out", str(tmp_path / "exp"), *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_a_trained_memory_is_not_replaced_without_resume_or_force(tmp_path, capsys):
    out = tmp_path / "exp"
    rc, text, _ = _run(tmp_path, capsys, "--segments", "12")
    assert rc == 0 and "segments completed" in text and "Windowed stability table" in text
    memory = (out / "memory.npz").read_bytes()
    vectors = CMAC.load(out / "memory.npz").memory_vectors()

    rc, _, err = _run(tmp_path, capsys, "--segments", "3")
    assert rc == 2 and "holds a run (12 segments in metrics.csv" in err and "--resume" in err and "--force" in err
    assert (out / "memory.npz").read_bytes() == memory and len(read_metric_rows(out / "metrics.csv")) == 12

    rc, text, err = _run(tmp_path, capsys, "--segments", "4", "--resume", "--json")
    assert rc == 0 and "resuming" in err
    rows = read_metric_rows(out / "metrics.csv")
    assert [r.segment for r in rows] == list(range(16))
    summary = json.loads(text[:text.rindex("}") + 1])
    assert summary["segments"] == 16 == json.loads((out / "summary.json").read_text())["segments"]
    assert CMAC.load(out / "memory.npz").memory_vectors() >= vectors      # trained on, not from nothing

    rc, text, err = _run(tmp_path, capsys, "--segments", "2", "--force", "--quiet")
    assert rc == 0 and text.startswith("wrote ") and text.count("\n") == 1 and err == ""
    assert [r.segment for r in read_metric_rows(out / "metrics.csv")] == [0, 1]


def test_an_empty_directory_is_a_fresh_run_and_resume_with_force_is_refused(tmp_path, capsys):
    (tmp_path / "exp").mkdir()
    rc, _, _ = _run(tmp_path, capsys, "--segments", "2", "--resume", "--force")
    assert rc == 0                                                 # an empty directory holds no run
    rc, _, err = _run(tmp_path, capsys, "--segments", "2", "--resume", "--force")
    assert rc == 2 and "contradict" in err
