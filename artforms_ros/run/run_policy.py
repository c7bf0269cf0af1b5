"""The policy of a run before any node starts: the task is usable (:func:`check_run_config`),
the output directory is new, continued or replaced (:func:`prepare_out_dir`), and the
``ROS_DOMAIN_ID`` is leased (:func:`choose_domain`)."""

from __future__ import annotations

import shutil
from pathlib import Path

from artforms_ros.core.errors import HierarchyError

__all__ = ["DEFAULT_DOMAINS", "RUN_FILES", "check_run_config", "missing_dirs", "remove_empty", "prepare_out_dir",
           "describe_run", "choose_domain"]


#: the range the default ROS_DOMAIN_ID of a run is leased from
DEFAULT_DOMAINS = (110, 232)


#: what a run leaves in its output directory (what --force removes)
RUN_FILES = ("metrics.csv", "summary.json", "memory.npz", "memory.kfield.npz", "task.json",
             "servo_feedforward.npz")


def check_run_config(cfg) -> None:
    """Refuse (TargetError) a run whose task TASK would refuse, before any node starts or any
    file is written: no target usable (not finite, or out of reach within the joint stops)."""
    from artforms_ros.core.sequencer import Sequencer

    from artforms_ros.core.arm import PlanarArm

    arm = PlanarArm.from_config(cfg)
    Sequencer(cfg["targets"], segments=1, reachable=lambda p: arm.reachable(p))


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
        raise HierarchyError("--resume and --force contradict each other")
    if resume:
        return describe_run(out)
    if force:
        for f in found:
            (out / f).unlink()
        shutil.rmtree(out / "logs", ignore_errors=True)
        return ""
    raise HierarchyError(f"output directory {out} holds a run ({describe_run(out)}); pass --resume to continue it, "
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


def choose_domain(domain_id: int | None):
    """(domain id, lease). A given id is leased exactly (the same lock a chosen one takes, so of
    two runs started together on one id the second is refused at once, the holder named) and
    refused when this package's nodes run there all the same (started by hand); the default is
    leased from DEFAULT_DOMAINS and must have no nodes at all."""
    from artforms_ros.ros.ros_domain import DomainBusyError, domain_nodes, lease_domain, package_nodes

    if domain_id is not None:
        try:
            lease = lease_domain(exact=int(domain_id))
        except DomainBusyError as e:
            raise HierarchyError(str(e)) from None
        ours = package_nodes(domain_nodes(int(domain_id)))
        if ours:
            lease.release()
            raise HierarchyError(f"ROS_DOMAIN_ID {domain_id} already runs {ours} (another artforms run?); two runs "
                                 "on one domain wreck each other: choose another --domain-id")
        return int(domain_id), lease
    try:
        lease = lease_domain(*DEFAULT_DOMAINS, accept=lambda d: not domain_nodes(d))
    except DomainBusyError as e:
        raise HierarchyError(str(e)) from None
    return lease.domain_id, lease
