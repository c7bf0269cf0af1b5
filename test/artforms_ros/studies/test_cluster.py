"""studies.cluster: jobs on the embedded Dask cluster come back tagged, every one, and a job's
exception reaches the caller."""

import pytest

from artforms_ros.studies.cluster import run_on_dask


def _square(x):
    return x * x


def _fail(x):
    raise ValueError(f"bad input {x}")


def test_every_job_comes_back_with_its_tag_on_two_workers():
    got = dict(run_on_dask([(f"j{k}", (k,)) for k in range(6)], _square, workers=2))
    assert got == {f"j{k}": k * k for k in range(6)}


def test_a_jobs_exception_is_raised_to_the_caller():
    with pytest.raises(ValueError, match="bad input 3"):
        list(run_on_dask([("only", (3,))], _fail, workers=1))
