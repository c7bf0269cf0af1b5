"""The sample bag every bags test reads."""

from pathlib import Path

import pytest

from bag_samples import write_sample


@pytest.fixture()
def sample(tmp_path: Path) -> Path:
    return write_sample(tmp_path / "run1")
