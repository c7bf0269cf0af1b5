import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from artforms_ros.core.cmac import CMAC, CMACConfig
from artforms_ros.core.errors import ConfigError, MemoryFileError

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
        "from artforms_ros.core.cmac import CMAC, CMACConfig\n"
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


def _memory_variants(p, tmp_path):
    """Crafted variants of the memory file ``p``: (name, bytes). Every one must be refused."""
    import io
    import json

    data = p.read_bytes()
    with np.load(p) as z:
        good = {k: z[k] for k in z.files}
    header = json.loads(bytes(good["header"]).decode())

    def npz(arrays, compressed=True):
        buf = io.BytesIO()
        (np.savez_compressed if compressed else np.savez)(buf, **arrays)
        return buf.getvalue()

    def with_header(h):
        return npz({**good, "header": np.frombuffer(json.dumps(h).encode(), dtype=np.uint8)})

    out = [("empty", b""), ("text", b"not a memory"), ("random", np.random.default_rng(1).bytes(4096)),
           ("tail", data + b"garbage after the archive"), ("tail_zero", data + b"\0" * 64)]
    out += [(f"truncated_{k}", data[: len(data) * k // 10]) for k in range(1, 10)]
    out += [(f"truncated_last_{k}", data[:-k]) for k in (1, 5, 21)]
    buf = io.BytesIO()
    np.save(buf, good["weights"])
    out.append(("npy_under_npz_name", buf.getvalue()))
    for name in ("header", "weights", "counts", "bitmap"):
        out.append((f"missing_{name}", npz({k: v for k, v in good.items() if k != name})))
    out.append(("extra_array", npz({**good, "extra": np.zeros(3)})))
    M = good["counts"].shape[0]
    out += [("bitmap_short", npz({**good, "bitmap": good["bitmap"][: M // 2]})),
            ("bitmap_long", npz({**good, "bitmap": np.zeros(2 * M, np.uint8)})),
            ("counts_short", npz({**good, "counts": good["counts"][:10]})),
            ("weights_transposed", npz({**good, "weights": np.ascontiguousarray(good["weights"].T)})),
            ("weights_float32", npz({**good, "weights": good["weights"].astype(np.float32)})),
            ("counts_int64", npz({**good, "counts": good["counts"].astype(np.int64)})),
            ("bitmap_bool", npz({**good, "bitmap": good["bitmap"].astype(bool)})),
            ("weights_nan", npz({**good, "weights": np.where(good["weights"] == 0, np.nan, good["weights"])})),
            ("header_int64", npz({**good, "header": good["header"].astype(np.int64)})),
            ("header_not_json", npz({**good, "header": np.frombuffer(b"{not json", dtype=np.uint8)})),
            ("header_not_utf8", npz({**good, "header": np.frombuffer(b"\xff\xfe\x00", dtype=np.uint8)}))]
    out += [("header_list", with_header([header])), ("header_string", with_header("artforms-cmac")),
            ("header_null", with_header(None))]
    for field in ("format", "version", "config", "checksum"):
        out.append((f"header_without_{field}", with_header({k: v for k, v in header.items() if k != field})))
    out += [("header_config_list", with_header({**header, "config": list(header["config"].values())})),
            ("header_config_unknown_field", with_header({**header, "config": {**header["config"], "x": 1}})),
            ("header_config_missing_field", with_header({**header, "config": {
                k: v for k, v in header["config"].items() if k != "memory_size"}})),
            ("header_config_bad_value", with_header({**header, "config": {**header["config"], "generalization": -3}})),
            ("header_config_other_size", with_header({**header, "config": {**header["config"], "memory_size": M // 2}})),
            ("header_checksum_number", with_header({**header, "checksum": 12345})),
            ("header_version_99", with_header({**header, "version": 99})),
            ("header_format_other", with_header({**header, "format": "something-else"}))]
    rng = np.random.default_rng(2)
    for name in ("weights", "counts", "bitmap"):     # a flipped byte inside each array, the zip rewritten intact
        for k in range(3):
            a = good[name].copy()
            raw = a.view(np.uint8).reshape(-1)
            raw[int(rng.integers(raw.size))] ^= 0x5A
            out.append((f"flipped_{name}_{k}", npz({**good, name: a})))
    for k in range(5):                                # a flipped byte anywhere in the file as stored
        bad = bytearray(data)
        bad[int(rng.integers(len(bad)))] ^= 0xFF
        out.append((f"flipped_file_{k}", bytes(bad)))
    return out


def test_every_crafted_memory_file_is_refused_and_left_as_it_was(tmp_path):
    """The memory reader validates before it uses anything: each crafted variant (format,
    truncation, tail, arrays missing or extra, shapes, dtypes, non-finite weights, headers of the
    wrong type or without fields, configurations that do not fit, a flipped byte in every array
    or anywhere in the file) is refused with a MemoryFileError naming the file, never another
    exception, and the file is not modified."""
    c = make()
    rng = np.random.default_rng(3)
    for _ in range(50):
        c.learn(np.r_[rng.uniform(-1, 1, 2), rng.uniform(1, 3, 3)], rng.normal(size=3), 0.5)
    p = c.save(tmp_path / "m.npz")
    variants = _memory_variants(p, tmp_path)
    assert len(variants) >= 60
    for name, blob in variants:
        f = tmp_path / f"{name}.npz"
        f.write_bytes(blob)
        if name.startswith("flipped_file"):
            # a flip in the archive's own bookkeeping (a timestamp) may leave every array intact
            try:
                d = CMAC.load(f, expect=c.config)
            except MemoryFileError as e:
                assert f.name in str(e)
            else:
                assert np.array_equal(d.weights, c.weights) and np.array_equal(d.counts, c.counts)
                assert np.array_equal(d.bitmap, c.bitmap), name
        else:
            with pytest.raises(MemoryFileError, match=str(f.name)):
                CMAC.load(f, expect=c.config)
        assert f.read_bytes() == blob, name
    assert CMAC.load(p, expect=c.config).memory_vectors() == c.memory_vectors()   # the original still loads


def test_a_version_1_memory_still_loads():
    """Memories written before the checksum covered the bitmap (format version 1) load; the next
    save writes version 2."""
    import io
    import json

    c = make()
    c.learn(X0, np.ones(3), 1.0)
    h = {"format": "artforms-cmac", "version": 1, "config": dataclasses.asdict(c.config),
         "checksum": c._checksum(1), "metadata": {}}
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "v1.npz"
        buf = io.BytesIO()
        np.savez_compressed(buf, header=np.frombuffer(json.dumps(h).encode(), dtype=np.uint8), weights=c.weights,
                            counts=c.counts, bitmap=c.bitmap)
        p.write_bytes(buf.getvalue())
        d2 = CMAC.load(p, expect=c.config)
        np.testing.assert_array_equal(d2.weights, c.weights)
        d2.save(p)
        assert CMAC.read_header(p)["version"] == 2


def test_memory_vectors_counts_the_rows_with_any_weight_as_the_numpy_expression_does():
    from artforms_ros.core.cmac import CMAC, CMACConfig

    m = CMAC(CMACConfig(input_dims=2, output_dims=3, quantization=(0.1, 0.1), generalization=4, memory_size=500))
    assert m.memory_vectors() == 0
    rng = np.random.default_rng(3)
    rows = rng.choice(500, 40, replace=False)
    m.weights[rows, rng.integers(0, 3, 40)] = rng.normal(size=40)
    m.weights[rows[0], :] = 0.0                 # written and back to zero: not in use
    m.weights[rows[1], 2] = np.nan              # a NaN counts as a weight (the old expression's "!= 0")
    assert m.memory_vectors() == int(np.count_nonzero(np.any(m.weights != 0.0, axis=1))) == 39
    assert m.memory_fraction() == pytest.approx(39 / 500)


def test_the_kernel_record_is_the_memory_itself_and_follows_a_replaced_array():
    from artforms_ros.core.cmac import CMAC, CMACConfig

    m = CMAC(CMACConfig(input_dims=2, output_dims=1, quantization=(0.1, 0.1), generalization=4, memory_size=64))
    rec = m.arrays
    assert rec.weights is m.weights and rec.bitmap is m.bitmap and rec.counts is m.counts and m.arrays is rec
    m.weights = m.weights.copy()
    assert m.arrays.weights is m.weights
