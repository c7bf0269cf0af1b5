"""splitmix64, the one home of its constants and its finaliser: a tiny generator usable inside
numba kernels, one state per planner, so runs are reproducible from a seed and independent of
numpy's or numba's global generators; and the finaliser :func:`_mix64` (scalar, in kernels) /
:func:`mix64_array` (numpy arrays) that the CMAC's hashing uses."""

from __future__ import annotations

import numpy as np
from numba import njit

#: splitmix64's increment (the golden ratio in 64 bits)
GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always")
def _mix64(z):
    """splitmix64's finaliser of one uint64.

    z               uint64         the value to mix
    """
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def mix64_array(z: np.ndarray) -> np.ndarray:
    """:func:`_mix64` of every element of a uint64 array (numpy)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def make_state(seed: int) -> np.ndarray:
    return np.array([np.uint64(seed & 0xFFFFFFFFFFFFFFFF) ^ np.uint64(0x5DEECE66D)], dtype=np.uint64)


@njit(cache=True)
def _next_u64(state):
    """splitmix64's next uint64.

    state           uint64[1]      the generator's state, advanced
    """
    state[0] += GOLDEN
    return _mix64(state[0])


@njit(cache=True)
def _uniform(state):
    """Uniform in [0, 1).

    state           uint64[1]      the generator's state, advanced
    """
    return np.float64(_next_u64(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _sign(state):
    """+1 or -1 with equal odds.

    state           uint64[1]      the generator's state, advanced
    """
    return 1.0 if _uniform(state) < 0.5 else -1.0
