"""ROS_DOMAIN_ID allocation on one machine, and a look at who else is on a domain.

* :func:`lease_domain` -- an exclusive lease on a domain id: an ``flock`` on
  ``<tmp>/artforms_ros_domains/domain_<id>.lock`` held as long as the lease (the process) lives.
  Every ``artforms run`` and every test process on this machine takes its domains through it,
  so two of them never pick the same id at the same time, whatever their pids (the lock goes
  away with the process, also after SIGKILL). A domain given by number (``--domain-id``) is
  leased the same way (``exact``), so two runs started together on it cannot both be admitted;
  the refusal names the holder (:func:`holder`). The process that holds a lease, and the
  processes it starts, get a borrowed handle on it (a test leases its domain and runs on it).
  Ids are 0..232: Fast DDS derives its UDP ports
  from the id (7400 + 250 * id + ...), and above 232 they leave the 16-bit port range.
* :func:`domain_nodes` -- the nodes a fresh participant discovers on a domain within a short
  wait (the graph of a private rclpy Context); :func:`package_nodes` picks this package's
  nodes out of them (``artforms run`` refuses a domain that already runs the hierarchy).

A lease protects only against processes that take their domain through this module; a foreign
ROS 2 program on the same id is found only by looking (:func:`domain_nodes`).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from artforms_ros.core.errors import ArtformsError

__all__ = ["MAX_DOMAIN_ID", "DomainLease", "DomainBusyError", "lease_domain", "holder", "domain_nodes", "package_nodes",
           "PACKAGE_NODE_NAMES", "lock_dir", "localhost_context"]

MAX_DOMAIN_ID = 232
#: node names of this package's hierarchy (launcher and launch file defaults)
PACKAGE_NODE_NAMES = frozenset({"servo_sim", "artforms_prim", "task_sim", "bag_recorder", "artforms_record"})


class DomainBusyError(ArtformsError):
    """No free ROS_DOMAIN_ID in the range asked for (or the one asked for is taken)."""


def lock_dir() -> Path:
    d = Path(os.environ.get("ARTFORMS_DOMAIN_LOCK_DIR") or Path(tempfile.gettempdir()) / "artforms_ros_domains")
    d.mkdir(parents=True, exist_ok=True)
    return d


@dataclass
class DomainLease:
    """An exclusive hold on ``domain_id`` until :meth:`release` (or the process's end)."""

    domain_id: int
    path: Path
    _fd: int | None = field(default=None, repr=False)

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None
                if _HELD.get(self.domain_id) is self:
                    del _HELD[self.domain_id]

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __del__(self) -> None:  # a lease dropped without release() must not keep the id forever
        try:
            self.release()
        except Exception:
            pass


#: the leases this process holds, by domain id (a second lease on one of them is this process's own)
_HELD: dict[int, DomainLease] = {}


def _lock_path(domain_id: int) -> Path:
    return lock_dir() / f"domain_{domain_id}.lock"


def _holder_pid(domain_id: int) -> int | None:
    try:
        return int(_lock_path(domain_id).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def _ancestors() -> set[int]:
    """The pids of this process's parent, its parent, ... (from /proc)."""
    out: set[int] = set()
    pid = os.getppid()
    while pid > 1 and pid not in out:
        out.add(pid)
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            break
    return out


def holder(domain_id: int) -> str:
    """Who holds the lease on ``domain_id``, as the lock file says: "process <pid> (<command>)"."""
    pid = _holder_pid(domain_id)
    if pid is None:
        return "another process"
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        cmd = ""
    return f"process {pid}" + (f" ({cmd[:120]})" if cmd else "")


def _try_lock(domain_id: int) -> DomainLease | None:
    path = _lock_path(domain_id)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    lease = DomainLease(domain_id, path, fd)
    _HELD[domain_id] = lease
    return lease


def lease_domain(lo: int = 1, hi: int = MAX_DOMAIN_ID, *, exact: int | None = None,
                 accept: Callable[[int], bool] | None = None) -> DomainLease:
    """Lease a free domain id in ``lo..hi`` (inclusive), or exactly ``exact``.

    The search starts at a pid-dependent offset (concurrent processes rarely try the same id
    first) and skips ids another process holds; ``accept(id)`` may veto a leased id (e.g. it has
    foreign nodes), which is then released and the search goes on. Raises DomainBusyError."""
    if exact is not None:
        if not 0 <= exact <= MAX_DOMAIN_ID:
            raise DomainBusyError(f"ROS_DOMAIN_ID {exact} is outside 0..{MAX_DOMAIN_ID}")
        own = _HELD.get(exact)
        if own is not None and own.held:
            # this process holds it already (a test that leased its domain, then runs on it):
            # a borrowed handle, whose release leaves the holder's lease alone
            return DomainLease(exact, own.path)
        lease = _try_lock(exact)
        if lease is None and _holder_pid(exact) in _ancestors():
            # held for this process by the one that started it (a test or a script that leased
            # the domain and runs `artforms run --domain-id` on it): borrowed as well
            return DomainLease(exact, _lock_path(exact))
        if lease is None:
            raise DomainBusyError(f"ROS_DOMAIN_ID {exact} is held by {holder(exact)} on this machine "
                                  f"(lock {_lock_path(exact)}); two runs on one domain wreck each "
                                  "other: choose another --domain-id")
        return lease
    if not 0 <= lo <= hi <= MAX_DOMAIN_ID:
        raise ValueError(f"domain range {lo}..{hi} is not within 0..{MAX_DOMAIN_ID}")
    n = hi - lo + 1
    start = os.getpid() % n
    vetoed = []
    for k in range(n):
        d = lo + (start + k) % n
        lease = _try_lock(d)
        if lease is None:
            continue
        if accept is not None and not accept(d):
            lease.release()
            vetoed.append(d)
            continue
        return lease
    raise DomainBusyError(f"no free ROS_DOMAIN_ID in {lo}..{hi} ({len(vetoed)} had foreign nodes, the rest are "
                          f"leased by other artforms processes); pass --domain-id")


def localhost_context(domain_id: int):
    """A private, initialised rclpy Context on ``domain_id`` with discovery kept on this machine
    (whatever this process's environment says), through the same loopback profile as the nodes
    (``dds.fastdds_env``; put into this process's environment for good); the caller shuts it
    down."""
    import rclpy
    from rclpy.context import Context

    from artforms_ros.ros.dds import PROFILE_VARS, fastdds_env

    ctx = Context()
    want = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    want.update(fastdds_env({**os.environ, **want}))   # the nodes' loopback profile (dds.py), if it applies
    # the profile stays: Fast DDS reads it when the participant is made (at the first node), and
    # this process's later participants and the nodes it starts (node_env) use the same one
    os.environ.update({k: v for k, v in want.items() if k in PROFILE_VARS})
    want = {k: v for k, v in want.items() if k not in PROFILE_VARS}
    old = {k: os.environ.get(k) for k in want}
    os.environ.update(want)
    try:
        rclpy.init(context=ctx, domain_id=int(domain_id))
    finally:
        for k, v in old.items():
            if v is None:
                del os.environ[k]
            else:
                os.environ[k] = v
    return ctx


def domain_nodes(domain_id: int, wait_s: float = 1.5, settle_s: float = 0.5) -> list[tuple[str, str]]:
    """(namespace, name) of the nodes seen on ``domain_id`` (localhost discovery) within ``wait_s``;
    returns early once the list has not grown for ``settle_s`` after the first node appeared."""
    import rclpy
    from rclpy.node import Node

    ctx = localhost_context(domain_id)
    node = None
    try:
        node = Node("artforms_domain_probe", context=ctx, enable_rosout=False, start_parameter_services=False)
        seen: list[tuple[str, str]] = []
        t0 = time.monotonic()
        t_change = None
        while time.monotonic() - t0 < wait_s:
            now_seen = [(ns, nm) for nm, ns in node.get_node_names_and_namespaces() if nm != node.get_name()]
            if len(now_seen) != len(seen):
                seen, t_change = now_seen, time.monotonic()
            elif t_change is not None and time.monotonic() - t_change >= settle_s:
                break
            time.sleep(0.05)
        return sorted(set(seen))
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def package_nodes(nodes: Iterable[tuple[str, str]]) -> list[str]:
    """The full names of this package's nodes among ``nodes`` ((namespace, name) pairs)."""
    return sorted(f"{ns.rstrip('/')}/{nm}" for ns, nm in nodes if nm in PACKAGE_NODE_NAMES)
