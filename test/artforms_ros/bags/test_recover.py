"""bags.recover: cut and garbage-tailed bags give a prefix of their messages and are repaired."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from artforms_ros import bags
from artforms_ros.core.errors import BagError

from bag_samples import N, message_ends, rosbags_count, mcap_count, chunk_ends, guaranteed


def test_truncated_copy_yields_every_complete_message_and_recovers(sample: Path, tmp_path: Path):
    src = sample / "run1_0.mcap"
    data = src.read_bytes()
    full = list(bags.read_raw(sample))
    ends = message_ends(data, [m.data for m in full])
    rng = np.random.default_rng(3)
    cuts = sorted(set(rng.integers(9, ends[-1] + 200, size=60).tolist()) | {ends[N], ends[N] - 1, len(data) - 1})
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    for cut in cuts:
        f = cut_dir / "killed.mcap"
        f.write_bytes(data[:cut])
        with pytest.warns(bags.BagTruncatedWarning):
            got = list(bags.read_raw(f))
        complete = sum(1 for e in ends if e <= cut)
        assert got == full[:complete], f"cut at {cut}: got {len(got)}, expected {complete}"

    # a killed recorder leaves a directory with the .mcap and no metadata.yaml
    killed = tmp_path / "killed"
    killed.mkdir()
    cut = ends[N]  # somewhere in the middle
    (killed / "killed_0.mcap").write_bytes(data[:cut])
    complete = sum(1 for e in ends if e <= cut)
    with pytest.warns(bags.BagTruncatedWarning):
        decoded = list(bags.read_messages(killed))
    assert len(decoded) == complete
    info = bags.recover_bag(killed, tmp_path / "fixed")
    assert not info.truncated and info.message_count == complete
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a recovered bag reads without any warning
        again = list(bags.read_raw(tmp_path / "fixed"))
    assert again == full[:complete]
    # and the recovered bag is a proper rosbag2 bag for rosbags, with QoS kept
    from rosbags.rosbag2 import Reader
    with Reader(tmp_path / "fixed") as reader:
        assert sum(c.msgcount for c in reader.connections) == complete
        conns = {c.topic: c for c in reader.connections}
        assert conns["target"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        assert len(list(reader.messages())) == complete


@pytest.mark.parametrize("where", ["after_footer", "after_cut"])
def test_garbage_tail_is_salvaged_and_recovered(sample: Path, tmp_path: Path, where: str):
    full = list(bags.read_raw(sample))
    data = (sample / "run1_0.mcap").read_bytes()
    ends = message_ends(data, [m.data for m in full])
    rng = np.random.default_rng(5)
    cut = len(data) if where == "after_footer" else ends[N] + 3  # killed mid-write, then junk
    bad = tmp_path / "bad"
    shutil.copytree(sample, bad)
    (bad / "run1_0.mcap").write_bytes(data[:cut] + rng.integers(0, 256, size=3000, dtype=np.uint8).tobytes())
    with pytest.warns(bags.BagTruncatedWarning, match="does not end properly"):
        got = list(bags.read_raw(bad))
    if where == "after_footer":
        assert got == full            # every byte before the junk checks out
    else:
        assert got == full[:len(got)] and len(got) >= guaranteed(ends, chunk_ends(data), cut) > N // 2
    expect = len(got)
    with pytest.raises(bags.BagTruncatedError):
        list(bags.read_raw(bad, strict=True))
    rep = bags.check_bag(bad)
    assert not rep.ok and rep.info.damage and rep.info.message_count == expect
    fixed = bags.recover_bag(bad, tmp_path / "fixed")
    assert fixed.healthy and fixed.message_count == expect
    assert bags.check_bag(tmp_path / "fixed").ok
    assert rosbags_count(tmp_path / "fixed") == expect
    assert mcap_count(tmp_path / "fixed" / "fixed_0.mcap") == expect


def test_fuzz_cut_and_garbage_tails_give_a_prefix_of_the_messages(sample: Path, tmp_path: Path):
    """Cut anywhere, then append zeros (a crashed file system), random bytes, or a copy of other
    bytes of the file (they look like MCAP records): every message from a CRC-checked chunk is
    the original in order, the messages of every chunk that ends before the cut come back, and
    after zeros nothing else does (a cut chunk's records are salvaged up to the cut)."""
    data = (sample / "run1_0.mcap").read_bytes()
    full = list(bags.read_raw(sample))
    ends = message_ends(data, [m.data for m in full])
    chunks = chunk_ends(data)
    rng = np.random.default_rng(17)
    f = tmp_path / "fuzz.mcap"
    exact = complete = 0
    for trial in range(150):
        cut = int(rng.integers(9, len(data)))
        kind = trial % 3
        size = int(rng.integers(1, 5000))
        if kind == 0:
            junk = bytes(size)
        elif kind == 1:
            junk = rng.integers(0, 256, size=size, dtype=np.uint8).tobytes()
        else:
            start = int(rng.integers(8, len(data) - 10))
            junk = data[start:start + size]
        f.write_bytes(data[:cut] + junk)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                got = list(bags.read_raw(f))
                unverified = bags.bag_info(f).salvaged_unverified
            except BagError as exc:  # only a file that happens to end in the magic counts as complete
                assert f.read_bytes().endswith(data[-8:]), (trial, cut, exc)
                complete += 1
                continue
        verified = len(got) - unverified
        assert got[:verified] == full[:verified], (trial, cut)
        assert len(got) >= guaranteed(ends, chunks, cut), (trial, cut)
        assert caught and all(issubclass(w.category, bags.BagTruncatedWarning) for w in caught)
        if kind == 0:
            assert got == full[:len(got)], (trial, cut)
        exact += got == full[:len(got)]
    print(f"\n{150 - complete} damaged files read, {exact} of them with only genuine messages "
          f"({complete} ended in the magic by chance: refused as corrupt)")
