import math
import subprocess
import sys

import numpy as np
import pytest

from artforms_ros.cmac import CMAC, CMACConfig
from artforms_ros.errors import ConfigError, MemoryFileError

Q = (0.04, 0.04, math.radians(0.8), math.radians(0.8), math.radians(0.8))


def make(field="rectangular", hashing="mixed", C=64, M=20000, seed=0):
    return CMAC(CMACConfig(5, 3, Q, generalization=C, memory_size=M, field=field, hashing=hashing, seed=seed))


X0 = np.array([0.6, -0.8, 1.6, 2.2, 2.4])


@pytest.mark.parametrize("field", ["rectangular", "tapered"])
@pytest.mark.parametrize("hashing", ["mixed", "unh"])
def test_eta_one_learns_one_sample_exactly(field, hashing):
    c = make(field, hashing)
    t = np.array([0.3, -1.25, 2.0])
    c.learn(X0, t, eta=1.0)
    np.testing.assert_allclose(c.lookup(X0), t, rtol=0, atol=1e-12)
    c.learn(X0, -t, eta=0.5)  # half way toward the new target
    np.testing.assert_allclose(c.lookup(X0), 0.0, atol=1e-12)


def test_generalization_reaches_C_codons_and_no_further():
    C = 32
    c = make(C=C, M=1 << 22)
    c.learn(X0, np.ones(3), eta=1.0)
    q = Q[2]
    base = math.floor(X0[2] / q) * q + 0.5 * q  # centre of X0's codon on coordinate 2
    x = X0.copy()
    for j in range(C + 4):
        x[2] = base + j * q
        expect = max(C - j, 0) / C
        assert c.lookup(x)[0] == pytest.approx(expect, abs=1e-12), j


def test_quantization_one_codon_moves_exactly_one_layer():
    c = make()
    q = Q[3]
    x = X0.copy()
    x[3] = 100 * q + 0.1 * q
    a0, _ = c.addresses(x)
    x2 = x.copy()
    x2[3] = 100 * q + 0.9 * q  # same codon
    assert np.array_equal(c.addresses(x2)[0], a0)
    x2[3] = 101 * q + 0.1 * q  # next codon: one layer's cell changes
    assert int(np.sum(c.addresses(x2)[0] != a0)) == 1


def test_quantization_is_in_physical_units():
    c = make()
    x = X0.copy()
    x[0] = 0.041  # hand codon 0.04: [0.04, 0.08) is one codon
    a, _ = c.addresses(x)
    x[0] = 0.079
    assert np.array_equal(c.addresses(x)[0], a)


@pytest.mark.parametrize("hashing", ["mixed", "unh"])
def test_hash_is_deterministic_across_processes(hashing):
    code = (
        "import numpy as np, math\n"
        "from artforms_ros.cmac import CMAC, CMACConfig\n"
        f"c = CMAC(CMACConfig(5, 3, {Q!r}, 64, 20000, 'rectangular', {hashing!r}, 7))\n"
        f"print(' '.join(map(str, c.addresses(np.array({X0.tolist()!r}))[0])))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONHASHSEED": "123", "PATH": ""})
    here = make(hashing=hashing, seed=7).addresses(X0)[0]
    assert list(map(int, out.stdout.split())) == here.tolist()


@pytest.mark.parametrize("field", ["rectangular", "tapered"])
@pytest.mark.parametrize("hashing", ["mixed", "unh"])
def test_compiled_and_numpy_paths_agree(field, hashing):
    a, b = make(field, hashing, M=5000), make(field, hashing, M=5000)
    rng = np.random.default_rng(3)
    for _ in range(300):
        x = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-7, 7, 3)]
        t = rng.normal(size=3)
        ad1, ac1 = a.addresses(x)
        ad2, ac2 = a.addresses_numpy(x)
        assert np.array_equal(ad1, ad2)
        np.testing.assert_allclose(ac1, ac2, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a.lookup(x), b.lookup_numpy(x), rtol=0, atol=1e-12)
        a.learn(x, t, 0.5)
        b.learn_numpy(x, t, 0.5)
    np.testing.assert_allclose(a.weights, b.weights, rtol=0, atol=1e-12)
    assert np.array_equal(a.counts, b.counts)


def test_learn_batch_equals_sequential_learning():
    a, b = make(), make()
    rng = np.random.default_rng(4)
    xs = np.column_stack([rng.uniform(-1, 1, (50, 2)), rng.uniform(1, 3, (50, 3))])
    ts = rng.normal(size=(50, 3))
    a.learn_batch(xs, ts, 0.5)
    for x, t in zip(xs, ts):
        b.learn(x, t, 0.5)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_allclose(a.lookup_batch(xs), np.array([b.lookup(x) for x in xs]))


def test_usage_bitmap_and_collision_statistics():
    c = make(M=20000)
    assert c.memory_vectors() == 0
    c.learn(X0, np.ones(3), 1.0)
    assert c.memory_vectors() == 64 - c.collision_stats(X0[None, :]).intra_sample_collisions
    assert c.memory_fraction() == pytest.approx(c.memory_vectors() / 20000)
    assert c.bitmap_count() == c.memory_vectors()
    c.clear_bitmap()
    assert c.bitmap_count() == 0 and c.memory_vectors() > 0
    c.lookup(X0)
    assert c.bitmap_count() > 0
    rng = np.random.default_rng(5)
    xs = np.column_stack([rng.uniform(-1, 1, (300, 2)), rng.uniform(0, 6, (300, 3))])
    small = make(M=500).collision_stats(xs)
    large = make(M=1 << 24).collision_stats(xs)
    assert small.shared_physical_cells > 0 and small.collision_fraction > 0.5
    assert large.collision_fraction < 0.01


def test_config_validation():
    with pytest.raises(ConfigError, match="quantization"):
        CMACConfig(5, 3, (0.1, 0.1), 64, 100)
    with pytest.raises(ConfigError, match="field"):
        CMACConfig(2, 1, (0.1, 0.1), 8, 100, field="gaussian")


def test_save_load_round_trip(tmp_path):
    c = make("tapered", "unh")
    rng = np.random.default_rng(6)
    for _ in range(20):
        c.learn(np.r_[rng.uniform(-1, 1, 2), rng.uniform(1, 3, 3)], rng.normal(size=3), 0.5)
    p = c.save(tmp_path / "m.npz", metadata={"who": "test"})
    d = CMAC.load(p, expect=c.config)
    np.testing.assert_array_equal(d.weights, c.weights)
    np.testing.assert_array_equal(d.counts, c.counts)
    np.testing.assert_array_equal(d.lookup(X0), c.lookup(X0))
    assert CMAC.read_header(p)["metadata"] == {"who": "test"}
    assert not list(tmp_path.glob("*.tmp"))  # atomic write leaves no temp file


def test_truncated_altered_or_mismatched_file_is_refused(tmp_path):
    c = make()
    c.learn(X0, np.ones(3), 1.0)
    p = c.save(tmp_path / "m.npz")
    data = p.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(MemoryFileError, match="truncated or corrupt"):
        CMAC.load(tmp_path / "trunc.npz")
    bad = bytearray(data)
    bad[len(bad) // 2] ^= 0xFF
    (tmp_path / "flip.npz").write_bytes(bytes(bad))
    with pytest.raises(MemoryFileError):
        CMAC.load(tmp_path / "flip.npz")
    other = CMACConfig(5, 3, Q, generalization=32, memory_size=20000)
    with pytest.raises(MemoryFileError, match="different CMAC"):
        CMAC.load(p, expect=other)
    with pytest.raises(MemoryFileError, match="does not exist"):
        CMAC.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_text("not a memory")
    with pytest.raises(MemoryFileError):
        CMAC.load(tmp_path / "junk.npz")


def test_altered_weights_fail_checksum(tmp_path):
    c = make()
    c.learn(X0, np.ones(3), 1.0)
    p = c.save(tmp_path / "m.npz")
    # rewrite a consistent zip whose weights differ but whose header (checksum) is the old one
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["weights"] = arrays["weights"].copy()
    arrays["weights"][0, 0] += 1.0
    np.savez(tmp_path / "tampered.npz", **arrays)
    with pytest.raises(MemoryFileError, match="checksum"):
        CMAC.load(tmp_path / "tampered.npz")
