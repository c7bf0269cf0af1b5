"""rng: splitmix64 (the generator inside the kernels) and its finaliser (the CMAC's hashing)."""

import numpy as np

from artforms_ros.core.rng import GOLDEN, make_state, _mix64, mix64_array, _next_u64, _sign, _uniform


def _splitmix64_reference(x: int, k: int) -> list[int]:
    """Vigna's splitmix64 in plain Python integers."""
    out, m = [], (1 << 64) - 1
    for _ in range(k):
        x = (x + 0x9E3779B97F4A7C15) & m
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m
        out.append(z ^ (z >> 31))
    return out


def test_next_u64_is_splitmix64_and_its_state_is_the_seed_scrambled():
    st = make_state(1234)
    x0 = int(st[0])
    assert x0 == 1234 ^ 0x5DEECE66D
    got = [int(_next_u64(st)) for _ in range(5)]
    assert got == _splitmix64_reference(x0, 5)
    assert int(st[0]) == (x0 + 5 * int(GOLDEN)) % (1 << 64)


def test_mix64_scalar_and_array_agree():
    z = np.array([0, 1, 2**63, 2**64 - 1, 0x123456789ABCDEF], dtype=np.uint64)
    np.testing.assert_array_equal(mix64_array(z), np.array([_mix64(v) for v in z], dtype=np.uint64))


def test_uniform_and_sign_are_reproducible_and_in_range():
    a, b = make_state(7), make_state(7)
    xa = np.array([_uniform(a) for _ in range(20000)])
    xb = np.array([_uniform(b) for _ in range(20000)])
    np.testing.assert_array_equal(xa, xb)
    assert 0.0 <= xa.min() and xa.max() < 1.0
    assert abs(xa.mean() - 0.5) < 0.01                       # 20000 draws: sd of the mean 0.002
    s = np.array([_sign(a) for _ in range(20000)])
    assert set(np.unique(s)) == {-1.0, 1.0} and abs(s.mean()) < 0.03
    c = make_state(8)
    assert [_uniform(c) for _ in range(3)] != list(xa[:3])    # another seed, another stream
