"""CMAC (Albus / UNH style) associative memory: the one home of hashing, receptive fields,
quantization, lookup, delta-rule learning, usage statistics and persistence.

Seed references: §2.5, §2.6.2.2 (qnt_vec), §4.6.4.5 (delta rule, eq. 4.8), §4.8.2.7 (usage),
§4.8.9 (additive hashing and its memory-size anomaly), §4.8.10.2 (bitmapping), Appendix B.

Structure
---------
* ``d`` inputs are quantized per coordinate: ``q_i = floor(x_i / quantization_i)`` (physical
  units per codon).
* ``C`` layers ("generalization"). Layer ``k`` displaces coordinate ``i`` by
  ``o_ki = (k * disp_i) mod C`` with ``disp`` the first ``d`` odd integers (UNH uniform lattice);
  its cell is ``c_ki = floor((q_i + o_ki) / C)`` and the position inside the cell is
  ``r_ki = (q_i + o_ki) mod C``.
* The physical address of layer ``k`` is a hash of ``(k, c_k)`` modulo the memory size ``M``:
  ``mixed`` (splitmix64 chain, well mixed, default) or ``unh`` (the seed's additive
  per-coordinate random tables followed by a modulus, kept to reproduce §4.8.9).
* Activation ``a_k`` is 1 (rectangular) or the linear taper (mean over coordinates of a
  triangular profile peaking at the cell centre, in ``(0, 1]``).
* Response ``y = sum_k a_k w[addr_k]``; learning ``w[addr_k] += eta (t - y) a_k / sum_j a_j^2``,
  which for rectangular fields is eq. 4.8 (``eta (t - y) / C``): ``eta = 1`` learns in one shot.

Two implementations of the single-sample path exist on purpose: ``*_numpy`` (vectorised numpy,
readable reference) and the numba kernels (``_cmac_lookup``/``_cmac_learn``, used by the planner's
compiled loop). Tests assert they agree.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile
import zlib
import dataclasses
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
from numba import njit

from artforms_ros.core.errors import ConfigError, MemoryFileError
from artforms_ros.core.rng import GOLDEN, _mix64, mix64_array

FORMAT_VERSION = 2   # 2: the checksum covers the access bitmap too
FIELD_RECTANGULAR = 0
FIELD_TAPERED = 1
HASH_MIXED = 0
HASH_UNH = 1
_FIELDS = {"rectangular": FIELD_RECTANGULAR, "tapered": FIELD_TAPERED}
_HASHES = {"mixed": HASH_MIXED, "unh": HASH_UNH}
UNH_TABLE_SIZE = 4096
UNH_TABLE_RANGE = 1 << 22



@dataclass(frozen=True)
class CMACConfig:
    """Immutable structure of a CMAC. ``quantization`` is in physical units per codon."""

    input_dims: int
    output_dims: int
    quantization: tuple[float, ...]
    generalization: int = 64
    memory_size: int = 20000
    field: str = "rectangular"
    hashing: str = "mixed"
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "quantization", tuple(float(q) for q in self.quantization))
        self.validate()

    def validate(self) -> None:
        if not isinstance(self.input_dims, (int, np.integer)) or self.input_dims < 1:
            raise ConfigError(f"CMAC input_dims must be a positive integer, got {self.input_dims!r}")
        if not isinstance(self.output_dims, (int, np.integer)) or self.output_dims < 1:
            raise ConfigError(f"CMAC output_dims must be a positive integer, got {self.output_dims!r}")
        if len(self.quantization) != self.input_dims:
            raise ConfigError(
                f"CMAC quantization has {len(self.quantization)} entries but input_dims is "
                f"{self.input_dims}: give one quantization (units per codon) per input coordinate")
        if not all(np.isfinite(q) and q > 0 for q in self.quantization):
            raise ConfigError(f"CMAC quantization entries must be finite and > 0, got {self.quantization}")
        if not isinstance(self.generalization, (int, np.integer)) or not 1 <= self.generalization <= 4096:
            raise ConfigError(f"CMAC generalization must be an integer in [1, 4096], got {self.generalization!r}")
        if not isinstance(self.memory_size, (int, np.integer)) or not 1 <= self.memory_size <= 1 << 31:
            raise ConfigError(f"CMAC memory_size must be an integer in [1, 2^31], got {self.memory_size!r}")
        if self.field not in _FIELDS:
            raise ConfigError(f"CMAC field must be one of {sorted(_FIELDS)}, got {self.field!r}")
        if self.hashing not in _HASHES:
            raise ConfigError(f"CMAC hashing must be one of {sorted(_HASHES)}, got {self.hashing!r}")

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)


# ---------------------------------------------------------------------------------------------
# Compiled kernels. They take a CMAC's arrays: weights f8[M, m], bitmap u1[M], counts u4[M] and
# its CMACTables (CMAC.tables). The kernels are not re-entrant per CMAC (qbuf is shared
# scratch): use one thread per CMAC.
# ---------------------------------------------------------------------------------------------
# integer structure vector CMACTables.ipar (int64[N_TP])
TP_LAYERS = 0     # C, the generalization
TP_MEMORY = 1     # M, the memory size (physical vectors)
TP_HASHING = 2    # HASH_MIXED or HASH_UNH
TP_FIELD = 3      # FIELD_RECTANGULAR or FIELD_TAPERED
TP_SEED = 4       # the hash seed (its 64 bits as an int64)
N_TP = 5


class CMACTables(NamedTuple):
    """The structure of a CMAC as the kernels take it (``d`` inputs, ``C`` layers)."""

    inv_q: np.ndarray    # float64[d]: 1 / quantization (codons per unit)
    offsets: np.ndarray  # int64[C, d]: displacement of layer k along coordinate i
    ipar: np.ndarray     # int64[N_TP]: TP_* above
    unh: np.ndarray      # int64[d+1, T]: the additive hash's random tables; row d is per layer
    qbuf: np.ndarray     # int64[2, d]: scratch (quantized coordinates split into cell and rest)


class CMACArrays(NamedTuple):
    """A CMAC's memory as the kernels take it (:attr:`CMAC.arrays`): the weights, the bitmap of
    cells ever written, the per-cell update counts and the structure."""

    weights: np.ndarray  # float64[M, m]: M memory vectors of the m outputs
    bitmap: np.ndarray   # uint8[M]: 1 where a vector was ever trained
    counts: np.ndarray   # uint32[M]: how often each vector was trained
    tables: CMACTables


_PRIME = np.uint64(0x100000001B3)


@njit(cache=True)
def _cmac_addresses(x, tables, addr, act):
    """Fill ``addr`` (int64[C]) and ``act`` (float64[C]); return sum of act**2.

    x       float64[d]  the input (physical units)
    tables  CMACTables
    addr    int64[C]    out: the physical address of each layer's cell
    act     float64[C]  out: each layer's activation

    Per coordinate the quantized value q = a*C + b is split once, so each layer's cell is
    a + [b + o_ki >= C] and its in-cell position b + o_ki (mod C): no division per layer."""
    inv_q = tables.inv_q
    off = tables.offsets
    ipar = tables.ipar
    unh = tables.unh
    C = ipar[TP_LAYERS]
    M = ipar[TP_MEMORY]
    hashing = ipar[TP_HASHING]
    fld = ipar[TP_FIELD]
    seed = np.uint64(ipar[TP_SEED])
    d = x.shape[0]
    T = unh.shape[1]
    qa = tables.qbuf[0]
    qb = tables.qbuf[1]
    for i in range(d):
        q = np.int64(np.floor(x[i] * inv_q[i]))
        a = q // C
        qa[i] = a
        qb[i] = q - a * C
    Mu = np.uint64(M)
    ss = 0.0
    for k in range(C):
        if hashing == HASH_MIXED:
            h = seed ^ (np.uint64(k + 1) * GOLDEN)
        else:
            hv = unh[d, k % T]
        taper = 0.0
        for i in range(d):
            r = qb[i] + off[k, i]
            c = qa[i]
            if r >= C:
                r -= C
                c += 1
            if hashing == HASH_MIXED:
                h = (h ^ np.uint64(c & 0xFFFFFFFFFFFF)) * _PRIME
            else:
                hv += unh[i, c % T]
            if fld == FIELD_TAPERED:
                taper += 1.0 - abs(2.0 * (r + 0.5) / C - 1.0)
        if hashing == HASH_MIXED:
            addr[k] = np.int64(_mix64(h) % Mu)
        else:
            addr[k] = hv % M
        a = 1.0 if fld == FIELD_RECTANGULAR else taper / d
        act[k] = a
        ss += a * a
    return ss


@njit(cache=True)
def _cmac_lookup_addr(weights, addr, act, out):
    """out (float64[m]) = the response sum_k act[k] * weights[addr[k]] at addresses already computed."""
    m = weights.shape[1]
    for j in range(m):
        out[j] = 0.0
    for k in range(addr.shape[0]):
        a = act[k]
        row = addr[k]
        for j in range(m):
            out[j] += a * weights[row, j]


@njit(cache=True)
def _cmac_learn_addr(weights, counts, addr, act, ss, target, eta, work):
    """One delta-rule step at pre-computed addresses; ``work`` (float64[m]) is scratch.

    weights         float64[M, m]  the memory, updated
    counts          uint32[M]      per-cell update counts, incremented (saturating)
    addr, act       int64[C], float64[C]  the addresses and activations (cmac_addresses)
    ss              float          the activations' sum of squares (cmac_addresses' return)
    target          float64[m]     the desired response
    eta             float          learning rate in (0, 1]
    work            float64[m]     scratch
    """
    _cmac_lookup_addr(weights, addr, act, work)
    m = weights.shape[1]
    for j in range(m):
        work[j] = eta * (target[j] - work[j]) / ss
    for k in range(addr.shape[0]):
        a = act[k]
        row = addr[k]
        for j in range(m):
            weights[row, j] += work[j] * a
        if counts[row] < 4294967295:
            counts[row] += 1


@njit(cache=True)
def _cmac_lookup(weights, bitmap, tables, x, addr, act, out):
    """Recall at ``x`` into ``out`` and mark the cells used in ``bitmap``.

    weights  float64[M, m]  the memory
    bitmap   uint8[M]       access marks, set to 1 for the cells used
    tables   CMACTables
    x        float64[d]     the input (physical units)
    addr     int64[C]       scratch: addresses
    act      float64[C]     scratch: activations
    out      float64[m]     the response
    """
    _cmac_addresses(x, tables, addr, act)
    for k in range(addr.shape[0]):
        bitmap[addr[k]] = 1
    _cmac_lookup_addr(weights, addr, act, out)


@njit(cache=True)
def _cmac_learn(weights, bitmap, counts, tables, x, target, eta, addr, act, work):
    """One delta-rule step toward ``target`` at ``x`` (eta = 1 learns it in one shot).

    weights  float64[M, m]  the memory, updated
    bitmap   uint8[M]       access marks, set to 1 for the cells used
    counts   uint32[M]      per-cell update counts, incremented (saturating)
    tables   CMACTables
    x        float64[d]     the input (physical units)
    target   float64[m]     the desired response
    eta      float          learning rate in (0, 1]
    addr     int64[C]       scratch: addresses
    act      float64[C]     scratch: activations
    work     float64[m]     scratch
    """
    ss = _cmac_addresses(x, tables, addr, act)
    for k in range(addr.shape[0]):
        bitmap[addr[k]] = 1
    _cmac_learn_addr(weights, counts, addr, act, ss, target, eta, work)


@njit(cache=True)
def _cmac_lookup_learn(weights, bitmap, counts, tables, x, target, eta, addr, act, out, work):
    """Recall at x into ``out`` (the response before learning), then learn ``target`` there;
    the addresses are computed once (the seed's rembr() + learn() on the same inp_vec).

    weights         float64[M, m]  the memory, updated
    bitmap          uint8[M]       access marks
    counts          uint32[M]      per-cell update counts
    tables          CMACTables
    x               float64[d]     the input (physical units)
    target          float64[m]     the desired response
    eta             float          learning rate in (0, 1]
    addr, act       int64[C], float64[C]  scratch
    out             float64[m]     out: the response before learning
    work            float64[m]     scratch
    """
    ss = _cmac_addresses(x, tables, addr, act)
    for k in range(addr.shape[0]):
        bitmap[addr[k]] = 1
    _cmac_lookup_addr(weights, addr, act, out)
    _cmac_learn_addr(weights, counts, addr, act, ss, target, eta, work)


@njit(cache=True)
def _learn_batch(weights, bitmap, counts, tables, xs, targets, eta, addr, act, work):
    """cmac_learn for every row of ``xs`` (the batch path of the CMAC class).

    weights, bitmap, counts, tables   the memory (as cmac_learn)
    xs              float64[k, d]  the inputs
    targets         float64[k, m]  the desired responses
    eta             float          learning rate
    addr, act, work  scratch (as cmac_learn)
    """
    for s in range(xs.shape[0]):
        _cmac_learn(weights, bitmap, counts, tables, xs[s], targets[s], eta, addr, act, work)


@njit(cache=True)
def _lookup_batch(weights, bitmap, tables, xs, addr, act, out):
    """cmac_lookup for every row of ``xs`` into the rows of ``out``.

    weights, bitmap, tables   the memory (as cmac_lookup)
    xs              float64[k, d]  the inputs
    addr, act       scratch
    out             float64[k, m]  out: the responses
    """
    for s in range(xs.shape[0]):
        _cmac_lookup(weights, bitmap, tables, xs[s], addr, act, out[s])


@njit(cache=True)
def _used_rows(W):
    """How many rows of ``W`` (float64[M, m]) hold a non-zero (or NaN) weight; the memory's U,
    counted without the M x m temporary a numpy expression makes (it is asked once a segment)."""
    used = 0
    for r in range(W.shape[0]):
        for j in range(W.shape[1]):
            if W[r, j] != 0.0:
                used += 1
                break
    return used


@njit(cache=True)
def _virtual_keys(x, tables, keys):
    """Full 64-bit key of each layer's virtual cell (before the modulus), for collision stats.

    x               float64[d]     the input (physical units)
    tables          CMACTables
    keys            uint64[C]      out: the keys
    """
    inv_q = tables.inv_q
    off = tables.offsets
    C = tables.ipar[TP_LAYERS]
    seed = np.uint64(tables.ipar[TP_SEED])
    d = x.shape[0]
    for k in range(C):
        h = seed ^ (np.uint64(k + 1) * GOLDEN)
        for i in range(d):
            q = np.int64(np.floor(x[i] * inv_q[i]))
            c = (q + off[k, i]) // C
            h = (h ^ np.uint64(c & 0xFFFFFFFFFFFF)) * _PRIME
        keys[k] = _mix64(h)


def _odd_displacements(d: int) -> np.ndarray:
    return np.arange(1, 2 * d, 2, dtype=np.int64)


@dataclass
class CollisionStats:
    """Hashing statistics over a set of visited inputs (Appendix B)."""

    samples: int
    virtual_cells: int          # distinct (layer, cell) pairs addressed
    physical_cells: int         # distinct physical addresses they map to
    shared_physical_cells: int  # physical cells that two or more virtual cells map to
    intra_sample_collisions: float  # mean number of layers per sample sharing an address

    @property
    def collision_fraction(self) -> float:
        return 0.0 if self.virtual_cells == 0 else 1.0 - self.physical_cells / self.virtual_cells


class CMAC:
    """A CMAC with mutable weights, access bitmap and per-cell training counts."""

    def __init__(self, config: CMACConfig):
        self.config = config
        C, M, d, m = config.generalization, config.memory_size, config.input_dims, config.output_dims
        self.weights = np.zeros((M, m), dtype=np.float64)
        self.bitmap = np.zeros(M, dtype=np.uint8)
        self.counts = np.zeros(M, dtype=np.uint32)
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, 0xC3AC]))
        # rows 0..d-1: per-coordinate random tables; row d: per-layer table (additive hash)
        self._unh = rng.integers(0, UNH_TABLE_RANGE, size=(d + 1, max(UNH_TABLE_SIZE, C)), dtype=np.int64)
        self._inv_q = 1.0 / np.asarray(config.quantization, dtype=np.float64)
        self._disp = _odd_displacements(d)
        self._off = (np.arange(C, dtype=np.int64)[:, None] * self._disp[None, :]) % C
        ipar = np.zeros(N_TP, dtype=np.int64)
        ipar[TP_LAYERS], ipar[TP_MEMORY] = C, M
        ipar[TP_HASHING], ipar[TP_FIELD] = _HASHES[config.hashing], _FIELDS[config.field]
        ipar[TP_SEED] = np.uint64(config.seed & 0xFFFFFFFFFFFFFFFF).astype(np.int64)
        self._tables = CMACTables(self._inv_q, self._off, ipar, self._unh, np.zeros((2, d), dtype=np.int64))
        self._addr = np.zeros(C, dtype=np.int64)
        self._act = np.zeros(C, dtype=np.float64)
        self._work = np.zeros(m, dtype=np.float64)

    # -- compiled single-sample path -------------------------------------------------------
    @property
    def arrays(self) -> CMACArrays:
        """The memory as one record for the kernels (the same arrays, not copies; kept while they
        are the memory's)."""
        rec = self.__dict__.get("_arrays")
        if rec is None or rec.weights is not self.weights or rec.bitmap is not self.bitmap or rec.counts is not self.counts:
            rec = self.__dict__["_arrays"] = CMACArrays(self.weights, self.bitmap, self.counts, self._tables)
        return rec

    @property
    def tables(self) -> CMACTables:
        """The structure the numba kernels take (see ``_cmac_addresses``)."""
        return self._tables

    def _check_x(self, x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.config.input_dims,):
            raise ValueError(f"CMAC input must have shape ({self.config.input_dims},), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"CMAC input must be finite, got {x}")
        return x

    def lookup(self, x: Sequence[float]) -> np.ndarray:
        out = np.zeros(self.config.output_dims)
        _cmac_lookup(self.weights, self.bitmap, self._tables, self._check_x(x), self._addr, self._act, out)
        return out

    def learn(self, x: Sequence[float], target: Sequence[float], eta: float = 1.0) -> None:
        t = np.asarray(target, dtype=np.float64)
        if t.shape != (self.config.output_dims,) or not np.all(np.isfinite(t)):
            raise ValueError(f"CMAC target must be finite with shape ({self.config.output_dims},), got {t}")
        _cmac_learn(self.weights, self.bitmap, self.counts, self._tables, self._check_x(x), t,
                   float(eta), self._addr, self._act, self._work)

    def learn_batch(self, xs: np.ndarray, targets: np.ndarray, eta: float = 1.0) -> None:
        """Sequential delta-rule steps over rows (sample order matters, as online)."""
        xs = np.ascontiguousarray(xs, dtype=np.float64)
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        if xs.ndim != 2 or xs.shape[1] != self.config.input_dims or targets.shape != (len(xs), self.config.output_dims):
            raise ValueError(f"learn_batch wants xs (N, {self.config.input_dims}) and targets "
                             f"(N, {self.config.output_dims}); got {xs.shape} and {targets.shape}")
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(targets))):
            raise ValueError("learn_batch inputs and targets must be finite")
        _learn_batch(self.weights, self.bitmap, self.counts, self._tables, xs, targets, float(eta),
                     self._addr, self._act, self._work)

    def lookup_batch(self, xs: np.ndarray) -> np.ndarray:
        xs = np.ascontiguousarray(xs, dtype=np.float64)
        if xs.ndim != 2 or xs.shape[1] != self.config.input_dims:
            raise ValueError(f"lookup_batch wants xs of shape (N, {self.config.input_dims}), got {xs.shape}")
        out = np.zeros((len(xs), self.config.output_dims))
        _lookup_batch(self.weights, self.bitmap, self._tables, xs, self._addr, self._act, out)
        return out

    def addresses(self, x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        addr = np.zeros(self.config.generalization, dtype=np.int64)
        act = np.zeros(self.config.generalization)
        _cmac_addresses(self._check_x(x), self._tables, addr, act)
        return addr, act

    def experience(self, x: Sequence[float]) -> float:
        """Mean number of training updates of the cells ``x`` activates (local training level)."""
        addr, _ = self.addresses(x)
        return float(self.counts[addr].mean())

    # -- plain numpy reference path --------------------------------------------------------
    def addresses_numpy(self, x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        x = self._check_x(x)
        C, M, d = cfg.generalization, cfg.memory_size, cfg.input_dims
        k = np.arange(C, dtype=np.int64)
        q = np.floor(x * self._inv_q).astype(np.int64)
        s = q[None, :] + (k[:, None] * self._disp[None, :]) % C   # (C, d)
        c = s // C
        r = s - c * C
        with np.errstate(over="ignore"):
            if cfg.hashing == "mixed":
                h = np.uint64(cfg.seed) ^ ((k + 1).astype(np.uint64) * GOLDEN)
                for i in range(d):
                    h = (h ^ (c[:, i] & 0xFFFFFFFFFFFF).astype(np.uint64)) * _PRIME
                addr = (mix64_array(h) % np.uint64(M)).astype(np.int64)
            else:
                T = self._unh.shape[1]
                hv = self._unh[d, k % T].copy()
                for i in range(d):
                    hv = hv + self._unh[i, c[:, i] % T]
                addr = hv % M
        if cfg.field == "rectangular":
            act = np.ones(C)
        else:
            act = (1.0 - np.abs(2.0 * (r + 0.5) / C - 1.0)).mean(axis=1)
        return addr, act

    def lookup_numpy(self, x: Sequence[float]) -> np.ndarray:
        addr, act = self.addresses_numpy(x)
        self.bitmap[addr] = 1
        return act @ self.weights[addr]

    def learn_numpy(self, x: Sequence[float], target: Sequence[float], eta: float = 1.0) -> None:
        addr, act = self.addresses_numpy(x)
        self.bitmap[addr] = 1
        y = act @ self.weights[addr]
        delta = eta * (np.asarray(target, dtype=np.float64) - y) / float(act @ act)
        np.add.at(self.weights, addr, act[:, None] * delta[None, :])
        np.add.at(self.counts, addr, 1)

    # -- statistics ------------------------------------------------------------------------
    def memory_vectors(self) -> int:
        """U: physical vectors with any non-zero weight (§4.8.2.7)."""
        return int(_used_rows(self.weights))

    def memory_fraction(self) -> float:
        """u = U / M."""
        return self.memory_vectors() / self.config.memory_size

    def bitmap_count(self) -> int:
        """Physical vectors accessed since the bitmap was last cleared (§4.8.10.2)."""
        return int(np.count_nonzero(self.bitmap))

    def clear_bitmap(self) -> None:
        self.bitmap[:] = 0

    def clear(self) -> None:
        self.weights[:] = 0.0
        self.bitmap[:] = 0
        self.counts[:] = 0

    def collision_stats(self, xs: np.ndarray) -> CollisionStats:
        xs = np.asarray(xs, dtype=np.float64)
        C = self.config.generalization
        keys = np.zeros(C, dtype=np.uint64)
        addr = np.zeros(C, dtype=np.int64)
        act = np.zeros(C)
        owners: dict[int, set[int]] = {}
        intra = 0
        for x in xs:
            x = self._check_x(x)
            _virtual_keys(x, self._tables, keys)
            _cmac_addresses(x, self._tables, addr, act)
            intra += C - len(np.unique(addr))
            for k in range(C):
                owners.setdefault(int(addr[k]), set()).add((k << 64) | int(keys[k]))
        virtual = set().union(*owners.values()) if owners else set()
        return CollisionStats(
            samples=len(xs), virtual_cells=len(virtual), physical_cells=len(owners),
            shared_physical_cells=sum(1 for v in owners.values() if len(v) > 1),
            intra_sample_collisions=intra / max(len(xs), 1))

    # -- persistence -----------------------------------------------------------------------
    def _checksum(self, version: int = FORMAT_VERSION) -> str:
        """SHA-256 over the configuration and the arrays: weights and counts (version 1), and the
        access bitmap too (version 2 on)."""
        h = hashlib.sha256()
        h.update(self.config.to_json().encode())
        for arr in (self.weights, self.counts) + ((self.bitmap,) if version >= 2 else ()):
            h.update(np.ascontiguousarray(arr).tobytes())
        return h.hexdigest()

    def save(self, path: str | os.PathLike[str], metadata: dict[str, Any] | None = None) -> Path:
        """Atomically write weights + config + checksum (temp file, fsync, rename, fsync dir)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header = {"format": "artforms-cmac", "version": FORMAT_VERSION, "config": asdict(self.config),
                  "checksum": self._checksum(), "metadata": metadata or {}}
        buf = io.BytesIO()
        np.savez_compressed(buf, header=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8),
                            weights=self.weights, counts=self.counts, bitmap=self.bitmap)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(buf.getbuffer())
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
        return path

    @staticmethod
    def read_header(path: str | os.PathLike[str]) -> dict[str, Any]:
        """The header of a memory file, validated (:func:`read_memory_file`)."""
        return read_memory_file(path)[0]

    @classmethod
    def load(cls, path: str | os.PathLike[str], expect: CMACConfig | None = None) -> "CMAC":
        """Load a memory; refuse (MemoryFileError) a file that is not a complete, intact memory
        (:func:`read_memory_file`) or whose configuration differs from ``expect``. The file is
        only read."""
        path = Path(path)
        header, config, arrays = read_memory_file(path)
        if expect is not None and config != expect:
            diffs = {k: (v, getattr(expect, k)) for k, v in asdict(config).items()
                     if getattr(expect, k) != (tuple(v) if isinstance(v, list) else v)}
            raise MemoryFileError(
                f"memory file {path} was made for a different CMAC (file vs expected: {diffs}); "
                "use a matching configuration or a new memory_file")
        cmac = cls(config)
        cmac.weights[:] = arrays["weights"]
        cmac.counts[:] = arrays["counts"]
        cmac.bitmap[:] = arrays["bitmap"]
        if cmac._checksum(header["version"]) != header["checksum"]:
            raise MemoryFileError(f"memory file {path} fails its checksum (altered or corrupt); "
                                  "restore it from a backup or delete it")
        return cmac


MEMORY_ARRAYS = ("header", "weights", "counts", "bitmap")
_ZIP_LOCAL = b"PK\x03\x04"
_ZIP_END = b"PK\x05\x06"
_NPY_MAGIC = b"\x93NUMPY"
READ_VERSIONS = (1, FORMAT_VERSION)   # version 1's checksum does not cover the bitmap


def read_memory_file(path: str | os.PathLike[str]) -> tuple[dict[str, Any], CMACConfig, dict[str, np.ndarray]]:
    """The one reader of a memory file: (header, configuration, arrays), every part checked
    before anything is used, else MemoryFileError naming the file and what is wrong: an .npz
    archive (not a bare .npy, not another file) that ends where its directory says (no tail),
    holding exactly the arrays header, weights, counts and bitmap; a header that is a JSON object
    with the format, a version this build reads, a configuration CMACConfig accepts and a
    checksum; the arrays of the dtype and shape that configuration makes. The checksum is
    checked by :meth:`CMAC.load` (it needs the arrays in place). The file is never written."""
    path = Path(path)
    fix = "restore it from a backup or delete it to start with an empty memory"
    if not path.is_file():
        raise MemoryFileError(f"memory file {path} does not exist")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise MemoryFileError(f"memory file {path} cannot be read ({e})") from e
    if raw[:6] == _NPY_MAGIC:
        raise MemoryFileError(f"memory file {path} is a single .npy array, not an ARTFORMS memory (.npz archive of "
                              f"header, weights, counts and bitmap, as CMAC.save writes); {fix}")
    if raw[:4] != _ZIP_LOCAL:
        raise MemoryFileError(f"memory file {path} is not an ARTFORMS memory ({len(raw)} bytes, not an .npz "
                              f"archive); {fix}")
    if len(raw) < 22 or raw[-22:-18] != _ZIP_END:
        raise MemoryFileError(f"memory file {path} is truncated or corrupt: it does not end where an .npz archive "
                              f"ends (cut short, or bytes appended after it); {fix}")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            names = set(z.files)
            if names != set(MEMORY_ARRAYS):
                raise MemoryFileError(
                    f"memory file {path} holds the arrays {sorted(names)}, a memory holds exactly "
                    f"{list(MEMORY_ARRAYS)}; {fix}")
            arrays = {k: z[k] for k in MEMORY_ARRAYS}
    except MemoryFileError:
        raise
    except (zipfile.BadZipFile, ValueError, KeyError, OSError, EOFError, zlib.error) as e:
        raise MemoryFileError(f"memory file {path} is truncated or corrupt ({e}); {fix}") from e
    hb = arrays["header"]
    if hb.dtype != np.uint8 or hb.ndim != 1:
        raise MemoryFileError(f"memory file {path}: its header is a {hb.dtype} array of shape {hb.shape}, "
                              f"not the bytes of a JSON object; {fix}")
    try:
        header = json.loads(hb.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise MemoryFileError(f"memory file {path}: its header is not JSON ({e}); {fix}") from e
    if not isinstance(header, dict):
        raise MemoryFileError(f"memory file {path}: its header is a JSON {type(header).__name__}, not an object; {fix}")
    if header.get("format") != "artforms-cmac":
        raise MemoryFileError(f"{path} is not an ARTFORMS CMAC memory file (header format {header.get('format')!r})")
    if header.get("version") not in READ_VERSIONS:
        raise MemoryFileError(f"{path} has memory format version {header.get('version')!r}, "
                              f"this build reads versions {list(READ_VERSIONS)}")
    for field, kind in (("config", dict), ("checksum", str)):
        if not isinstance(header.get(field), kind):
            raise MemoryFileError(f"memory file {path}: its header has no {field} ({kind.__name__}) but "
                                  f"{header.get(field)!r}; {fix}")
    cfg_data = dict(header["config"])
    fields = {f.name for f in dataclasses.fields(CMACConfig)}
    if set(cfg_data) != fields:
        raise MemoryFileError(f"{path} holds an invalid CMAC configuration: fields {sorted(set(cfg_data) ^ fields)} "
                              "missing or unknown; " + fix)
    try:
        if isinstance(cfg_data.get("quantization"), list):
            cfg_data["quantization"] = tuple(cfg_data["quantization"])
        config = CMACConfig(**cfg_data)
    except (TypeError, ValueError, ConfigError) as e:
        raise MemoryFileError(f"{path} holds an invalid CMAC configuration: {e}") from e
    M, m = config.memory_size, config.output_dims
    for name, dtype, shape in (("weights", np.float64, (M, m)), ("counts", np.uint32, (M,)),
                               ("bitmap", np.uint8, (M,))):
        a = arrays[name]
        if a.dtype != dtype or a.shape != shape:
            raise MemoryFileError(f"memory file {path}: {name} is {a.dtype} of shape {a.shape}, its configuration "
                                  f"makes {np.dtype(dtype)} of shape {shape}; {fix}")
    if not np.all(np.isfinite(arrays["weights"])):
        raise MemoryFileError(f"memory file {path}: its weights hold values that are not finite; {fix}")
    return header, config, arrays


__all__ = ["CMAC", "CMACConfig", "CMACTables", "CollisionStats", "_cmac_lookup", "_cmac_learn", "_cmac_addresses",
           "_cmac_lookup_addr", "_cmac_learn_addr", "FORMAT_VERSION", "read_memory_file"]
