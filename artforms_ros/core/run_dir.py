"""A run's output directory, for ``artforms run`` and ``artforms experiment`` alike: a new one,
one that holds a run and is continued (``resume``) or replaced (``force``), or refused; and the
directories a refused run made, removed again."""

from __future__ import annotations

import shutil
from pathlib import Path

from artforms_ros.core.errors import OutputDirError

__all__ = ["RUN_FILES", "describe_run", "missing_dirs", "prepare_out_dir", "remove_empty"]


#: what a run leaves in its output directory (what --force removes)
RUN_FILES = ("metrics.csv", "summary.json", "memory.npz", "memory.kfield.npz", "task.json",
             "servo_feedforward.npz")


def missing_dirs(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet, deepest first."""
    out = []
    p = Path(path).absolute()
    while not p.exists():
        out.append(p)
        p = p.parent
    return out


def remove_empty(dirs: list[Path]) -> None:
    """Remove the directories of :func:`missing_dirs` again, deepest first, where still empty."""
    for d in dirs:
        try:
            d.rmdir()
        except OSError:
            return


def prepare_out_dir(out: Path, *, resume: bool, force: bool) -> str:
    """Check ``out`` before a run: a directory holding a run is continued (``resume``), cleared
    (``force``) or refused (HierarchyError). Returns what is resumed ("" for a fresh run)."""
    found = [f for f in RUN_FILES if (out / f).is_file()]
    if not found:
        return ""
    if resume and force:
        raise OutputDirError("--resume and --force contradict each other")
    if resume:
        return describe_run(out)
    if force:
        for f in found:
            (out / f).unlink()
        shutil.rmtree(out / "logs", ignore_errors=True)
        return ""
    raise OutputDirError(f"output directory {out} holds a run ({describe_run(out)}); pass --resume to continue it, "
                         f"--force to replace it, or choose another --out")


def describe_run(out: Path) -> str:
    """One line: what a run directory holds (segments in metrics.csv, memory vectors)."""
    from artforms_ros.core.metrics import read_metric_rows

    parts = []
    if (out / "metrics.csv").is_file():
        parts.append(f"{len(read_metric_rows(out / 'metrics.csv'))} segments in metrics.csv")
    if (out / "memory.npz").is_file():
        try:
            from artforms_ros.core.cmac import CMAC

            parts.append(f"memory.npz with {CMAC.load(out / 'memory.npz').memory_vectors()} vectors")
        except Exception as e:  # reported; PRIM refuses a corrupt memory at start-up with the reason
            parts.append(f"memory.npz that does not load ({e})")
    if (out / "task.json").is_file():
        parts.append("task.json")
    return ", ".join(parts) or "files of a run"
