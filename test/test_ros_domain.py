"""ROS_DOMAIN_ID leases: concurrent processes never get the same id; a lease ends with its process."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from artforms_ros.ros_domain import MAX_DOMAIN_ID, DomainBusyError, lease_domain, package_nodes


@pytest.fixture(autouse=True)
def _private_lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ARTFORMS_DOMAIN_LOCK_DIR", str(tmp_path / "locks"))


HOLDER = textwrap.dedent("""
    import sys, time
    from artforms_ros.ros_domain import lease_domain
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
        with pytest.raises(DomainBusyError, match="in use by another artforms process"):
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
