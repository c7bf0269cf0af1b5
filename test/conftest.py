"""Shared fixtures. Node tests: ``ros_domain`` (a ROS_DOMAIN_ID leased for the test, set in the
environment, never shared with a concurrent pytest or ``artforms run`` on this machine),
``ros_domains`` (lease more ids), ``ros_context`` (a private rclpy Context on the leased domain,
shut down afterwards). Bounded spinning: ``ros_testing.spin_until`` / ``NodeHarness``.

rclpy is required: with ``CI=true`` a missing rclpy fails the run at once instead of
skipping the node tests; elsewhere the node test files are left out with one line saying so
(at the end of the run)."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
try:
    import rclpy  # noqa: F401
    HAVE_RCLPY = True
except ImportError:
    HAVE_RCLPY = False
#: a test file that needs rclpy mentions one of these
_ROS_MARKERS = ("rclpy", "ros_testing", "hierarchy_testing", "ros_context", "ros_domain")


def pytest_configure(config):
    # DDS traffic of any node test stays on this machine.
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "test"))   # the helpers beside this file (ros_testing) for the test tree below
    if not HAVE_RCLPY and os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        raise pytest.UsageError("rclpy is not importable: the node tests cannot run (CI=true refuses to skip "
                                "them); run scripts/setup.sh")


def pytest_ignore_collect(collection_path, config):
    if HAVE_RCLPY or collection_path.suffix != ".py" or not collection_path.name.startswith("test_"):
        return None
    if any(m in collection_path.read_text(errors="replace") for m in _ROS_MARKERS):
        return True
    return None


def pytest_terminal_summary(terminalreporter):
    if not HAVE_RCLPY:
        terminalreporter.write_line("WARNING: rclpy not importable: node test files are not collected "
                                    "(scripts/setup.sh installs it)", yellow=True)


@pytest.fixture
def config_dir() -> Path:
    return CONFIG


@pytest.fixture
def ros_domains():
    """``lease()`` -> a fresh ROS_DOMAIN_ID held until the test ends."""
    from artforms_ros.ros.ros_domain import lease_domain

    leases = []

    def lease() -> int:
        leases.append(lease_domain())
        return leases[-1].domain_id

    try:
        yield lease
    finally:
        for le in leases:
            le.release()


@pytest.fixture
def ros_domain(ros_domains, monkeypatch) -> int:
    """A leased ROS_DOMAIN_ID, also set (with LOCALHOST discovery) in this test's environment."""
    d = ros_domains()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(d))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return d


@pytest.fixture
def ros_context(ros_domain):
    """A private rclpy Context on the test's leased domain."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)
