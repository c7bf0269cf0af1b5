"""A run's output directory, for ``artforms run`` and ``artforms experiment`` alike: a new one,
one that holds a run and is continued (``resume``) or replaced (``force``), or refused; the
directories a refused run made, removed again; and ``run.json``, what ``artforms run`` ran there
(its configuration, namespace, joint names and every bag it recorded into it), so that a run's
directory leads to its bag (``artforms view RUN_DIR``)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from artforms_ros.core.errors import OutputDirError
from artforms_ros.core.paths import MEMORY_SIDECARS

__all__ = ["RUN_FILES", "RUN_MANIFEST", "describe_run", "missing_dirs", "prepare_out_dir", "remove_empty",
           "read_run_manifest", "record_run"]


#: what a run leaves in its output directory (what --force removes)
RUN_FILES = ("metrics.csv", "summary.json", "memory.npz", *(f"memory.{tag}.npz" for tag in MEMORY_SIDECARS),
             "task.json", "servo_feedforward.npz")
#: what artforms run ran in the directory (not a sign of a run by itself: a run that stopped at
#: start-up leaves it, and the next one may take the directory); --force removes it too
RUN_MANIFEST = "run.json"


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
        (out / RUN_MANIFEST).unlink(missing_ok=True)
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


def read_run_manifest(out: Path) -> dict[str, Any]:
    """``out``'s ``run.json``: ``config``, ``namespace``, ``joint_names``, ``joint_states_topic``,
    ``hand_type``, ``driver`` of the run and ``bags``, every bag recorded into the directory, the
    last run's last (None for a run not recorded). OutputDirError when there is none or it does
    not read."""
    path = Path(out) / RUN_MANIFEST
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise OutputDirError(f"{out} has no {RUN_MANIFEST}: it is not the output directory of an artforms run "
                             "(artforms experiment records no bag)") from None
    except (OSError, ValueError) as e:
        raise OutputDirError(f"{path} does not read ({e}); give the bag itself") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("bags"), list):
        raise OutputDirError(f"{path} is not a run's manifest (no 'bags' list); give the bag itself")
    return doc


def record_run(out: Path, settings: dict[str, Any], bag: Path | None) -> None:
    """Write ``out``'s ``run.json`` (atomically) for a run starting now: ``settings`` (the run's
    configuration path, namespace, joint names, ...) and its bag after the bags of the runs it
    continues (a resumed run keeps their list; a fresh one starts it)."""
    from artforms_ros.core.paths import write_text_atomic

    path = Path(out) / RUN_MANIFEST
    bags: list[Any] = []
    if path.is_file():
        try:
            bags = list(read_run_manifest(out)["bags"])
        except OutputDirError:
            bags = []      # an unreadable manifest is replaced: the bags it named are still on disk
    doc = {**settings, "bags": bags + [str(bag) if bag is not None else None]}
    write_text_atomic(path, json.dumps(doc, indent=2) + "\n")
