"""run.run_policy: a run's task refused before any node starts (no targets, none usable). The domain
choice needs two processes (the leases are per process): test_ros_domain.py runs it."""

import pytest

from artforms_ros.core.config import load_config
from artforms_ros.core.errors import ConfigError, TargetError
from artforms_ros.run.run_policy import check_run_config


def test_a_task_with_no_usable_target_is_refused_before_anything_starts(tmp_path):
    f = tmp_path / "arm.yaml"
    f.write_text("artforms:\n  linkages: [10, 12, 15]\n")
    with pytest.raises(ConfigError, match="gives no targets"):
        check_run_config(load_config(f))
    with pytest.raises((TargetError, ConfigError), match="reach|target"):
        check_run_config(load_config(f, {"targets": [[500.0, 0.0]]}))
    check_run_config(load_config(f, {"targets": [[5.0, 25.0], [500.0, 0.0]]}))   # one usable is enough

