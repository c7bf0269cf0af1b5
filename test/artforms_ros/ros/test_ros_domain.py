"""ROS_DOMAIN_ID leases: concurrent processes never get the same id; a lease ends with its process."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from artforms_ros.ros.ros_domain import MAX_DOMAIN_ID, DomainBusyError, lease_domain, package_nodes


@pytest.fixture(autouse=True)
def _private_lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ARTFORMS_DOMAIN_LOCK_DIR", str(tmp_path / "locks"))


HOLDER = textwrap.dedent("""
    import sys, time
    from artforms_ros.ros.ros_domain import lease_domain
    lease = lease_domain(int(sys.argv[1]), int(sys.argv[2]))
    print(lease.domain_id, flush=True)
    sys.stdin.read()          # hold until the test closes stdin
""")


def test_concurrent_processes_get_distinct_domains_and_locks_die_with_them():
    # 6 processes on a range of 6 ids: all distinct, whatever their pids
    procs = [subprocess.Popen([sys.executable, "-c", HOLDER, "10", "15"], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for _ in range(6)]
    try:
        got = [int(p.stdout.readline()) for p in procs]
        assert sorted(got) == list(range(10, 16))
        with pytest.raises(DomainBusyError, match="no free ROS_DOMAIN_ID in 10..15"):
            lease_domain(10, 15)
        with pytest.raises(DomainBusyError, match=rf"held by process {procs[0].pid} "):
            lease_domain(exact=got[0])
        procs[0].kill()           # SIGKILL: the kernel drops the flock
        procs[0].wait()
        with lease_domain(10, 15) as le:
            assert le.domain_id == got[0]
    finally:
        for p in procs:
            if p.poll() is None:
                p.stdin.close()
                p.wait(timeout=10)


def test_lease_release_accept_veto_and_bounds():
    a = lease_domain(20, 21)
    b = lease_domain(20, 21)
    assert {a.domain_id, b.domain_id} == {20, 21}
    a.release()
    assert not a.held
    with lease_domain(20, 21) as c:
        assert c.domain_id == a.domain_id
    b.release()
    # a vetoed id is skipped (and not kept)
    with lease_domain(30, 32, accept=lambda d: d == 32) as d:
        assert d.domain_id == 32
    with pytest.raises(DomainBusyError, match="had foreign nodes"):
        lease_domain(30, 31, accept=lambda d: False)
    with lease_domain(30, 31) as e:   # the vetoed ids were released
        assert e.domain_id in (30, 31)
    with pytest.raises(DomainBusyError, match="outside"):
        lease_domain(exact=MAX_DOMAIN_ID + 1)
    with pytest.raises(ValueError):
        lease_domain(0, MAX_DOMAIN_ID + 5)


def test_package_nodes_picks_this_packages_names():
    seen = [("/", "artforms_prim"), ("/arm", "servo_sim"), ("/", "talker"), ("/", "task_sim")]
    assert package_nodes(seen) == ["/arm/servo_sim", "/artforms_prim", "/task_sim"]


RUNNER = textwrap.dedent("""
    import sys
    from artforms_ros.core.errors import HierarchyError
    from artforms_ros.run.run_policy import choose_domain
    sys.stdin.readline()      # start together
    try:
        domain, lease = choose_domain(int(sys.argv[1]))
        print("admitted", flush=True)
    except HierarchyError as e:
        print("refused", e, flush=True)
    sys.stdin.read()          # hold until the test closes stdin
""")


def test_two_runs_started_together_on_one_domain_id_admit_one_and_name_it_to_the_other(tmp_path):
    """`artforms run --domain-id D` twice at the same instant: the given id is leased like a
    chosen one, so one run is admitted and the other refused at once with the holder's pid; ten
    rounds in a row. The lease also holds against a later lease in this process only for itself
    (a borrowed handle: this process's own lease is not taken away)."""
    import os

    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    for rnd in range(10):
        d = 200 + rnd
        procs = [subprocess.Popen([sys.executable, "-c", RUNNER, str(d)], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, env=env) for _ in range(2)]
        try:
            for p in procs:
                p.stdin.write("go\n")
                p.stdin.flush()
            lines = [p.stdout.readline().strip() for p in procs]
            admitted = [i for i, ln in enumerate(lines) if ln == "admitted"]
            assert len(admitted) == 1, (rnd, lines)
            other = lines[1 - admitted[0]]
            assert other.startswith("refused") and f"held by process {procs[admitted[0]].pid} " in other, other
        finally:
            for p in procs:
                p.stdin.close()
                p.wait(timeout=20)
    own = lease_domain(exact=210)
    borrowed = lease_domain(exact=210)
    borrowed.release()
    assert own.held
    own.release()
