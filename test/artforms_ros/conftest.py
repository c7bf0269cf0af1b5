"""``ros``: the in-process hierarchy harness (test/hierarchy_testing.py) on the test's private rclpy
Context, closed afterwards."""

import pytest


@pytest.fixture()
def ros(ros_context, tmp_path):
    from hierarchy_testing import Harness

    with Harness(ros_context, tmp_path) as h:
        yield h
