"""The one parameter-spec type: :class:`ParamSpec`, its value check and its documentation.

Every parameter of ARTFORMS-ROS is a ``ParamSpec``: the configuration schema
(``config.SCHEMA``) and each node's own table (``PARAMS`` in the module beside the node, e.g.
``prim_params.PARAMS`` for ``prim_node``; the table modules, like this one, import no ROS, so
``artforms params`` and the documentation read every table without rclpy). A spec says
everything the code needs to declare, check, document and refuse the parameter: its type
(``kind``), default, unit, range or choices, the list length tied to ``num_joints``, the seed's
ARM.INI name, and :class:`Change`, what a running node does with a new value. Which parameters
may change at run time is read off ``change``; there is no second list of them.

ROS-free: ``ros_params`` turns specs into declared ROS parameters, descriptors and the
set-parameters callback; ``config`` validates configurations with :func:`coerce`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from enum import Enum
from typing import Any, Iterable, Literal, get_args

from artforms_ros.core.errors import ConfigError

__all__ = ["Kind", "KINDS", "Change", "ParamSpec", "coerce", "range_text", "runtime_names", "spec_table",
           "markdown_rows", "describe_line"]

#: a parameter's type. ``point_list``: a non-empty list of [x, y] pairs, ``points``: the same,
#: possibly empty (both are flat double arrays ``[x0, y0, x1, y1, ...]`` as ROS parameters)
Kind = Literal["int", "float", "bool", "str", "float_list", "str_list", "point_list", "points"]
KINDS: tuple[str, ...] = get_args(Kind)
_NUMERIC = ("int", "float", "float_list", "point_list", "points")
_LISTS = ("float_list", "str_list", "point_list", "points")


class Change(Enum):
    """What a running node does with a new value (``ros2 param set``)."""

    #: the node takes the new value while it runs (the whole set is validated first)
    RUNTIME = "changeable"
    #: read at start-up: a change is refused with the reason (restart the node with it)
    RESTART = "restart"
    #: declared read-only to ROS (``ros2 param describe`` says so): fixed for the node's life,
    #: e.g. it shapes the memories or the wiring
    READ_ONLY = "read-only"


@dataclass(frozen=True)
class ParamSpec:
    """One parameter. Checked when it is made (a wrong table fails at import, naming the entry)."""

    name: str
    default: Any
    kind: Kind
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] | None = None
    length: Literal["n", "n-1"] | None = None   # list length tied to num_joints
    arm_ini: str = ""          # the seed's ARM.INI name (Appendix F part II), "" if new
    change: Change = Change.RESTART

    def __post_init__(self) -> None:
        where = f"parameter spec '{self.name}'"
        if not self.name or not self.name.replace("_", "").isalnum():
            raise ConfigError(f"{where}: a name is letters, digits and '_'")
        if self.kind not in KINDS:
            raise ConfigError(f"{where}: kind {self.kind!r} is not one of {list(KINDS)}")
        if not isinstance(self.change, Change):
            raise ConfigError(f"{where}: change must be a Change, got {self.change!r}")
        if not self.description:
            raise ConfigError(f"{where}: needs a description (it is the documentation)")
        if (self.low is not None or self.high is not None) and self.kind not in _NUMERIC:
            raise ConfigError(f"{where}: a range applies to numbers, not to kind {self.kind!r}")
        if self.low is not None and self.high is not None and self.low > self.high:
            raise ConfigError(f"{where}: low {self.low} is above high {self.high}")
        if self.length is not None and (self.kind not in _LISTS or self.length not in ("n", "n-1")):
            raise ConfigError(f"{where}: length {self.length!r} needs a list kind and 'n' or 'n-1'")
        if self.choices is not None and not isinstance(self.choices, tuple):
            raise ConfigError(f"{where}: choices must be a tuple")
        try:
            coerce(self, self.default)
        except ConfigError as e:
            raise ConfigError(f"{where}: its default does not pass its own check: {e}") from None

    @property
    def runtime_changeable(self) -> bool:
        return self.change is Change.RUNTIME

    @property
    def read_only(self) -> bool:
        return self.change is Change.READ_ONLY


def runtime_names(specs: Iterable[ParamSpec]) -> frozenset[str]:
    """The names of ``specs`` that may change while a node runs."""
    return frozenset(p.name for p in specs if p.runtime_changeable)


def spec_table(*groups: Iterable[ParamSpec]) -> tuple[ParamSpec, ...]:
    """The specs of ``groups`` as one table; a name given twice is an error."""
    out = tuple(p for g in groups for p in g)
    seen: set[str] = set()
    for p in out:
        if p.name in seen:
            raise ConfigError(f"parameter '{p.name}' is specified twice in one table")
        seen.add(p.name)
    return out


# ---------------------------------------------------------------------------------------------
# the value check


# YAML 1.1 (PyYAML) reads 1e9 and 1.0e9 as strings: it wants a dot and a signed exponent (1.0e+9)
_EXPONENT_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _as_float(name: str, v: Any) -> float:
    if isinstance(v, str) and _EXPONENT_FLOAT.fullmatch(v.strip()):
        v = float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"parameter '{name}' must be a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ConfigError(f"parameter '{name}' must be finite, got {v!r}")
    return f


def _check_range(p: ParamSpec, v: float, where: str = "") -> None:
    if p.low is not None and v < p.low or p.high is not None and v > p.high:
        lo = "-inf" if p.low is None else p.low
        hi = "inf" if p.high is None else p.high
        raise ConfigError(f"parameter '{p.name}'{where} = {v} is out of range [{lo}, {hi}]"
                          + (f" ({p.unit})" if p.unit else ""))


def coerce(p: ParamSpec, v: Any) -> Any:
    """Check one value against its spec and return it in canonical form (ConfigError naming
    the parameter otherwise). List lengths tied to num_joints are checked by ``make_config``."""
    if p.kind == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            else:
                raise ConfigError(f"parameter '{p.name}' must be an integer, got {v!r}")
        _check_range(p, v)
    elif p.kind == "float":
        v = _as_float(p.name, v)
        _check_range(p, v)
    elif p.kind == "bool":
        if not isinstance(v, bool):
            raise ConfigError(f"parameter '{p.name}' must be true or false, got {v!r}")
    elif p.kind == "str":
        if not isinstance(v, str):
            raise ConfigError(f"parameter '{p.name}' must be a string, got {v!r}")
    elif p.kind == "str_list":
        if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
            raise ConfigError(f"parameter '{p.name}' must be a list of strings, got {v!r}")
        v = list(v)
    elif p.kind == "float_list":
        if not isinstance(v, (list, tuple)):
            raise ConfigError(f"parameter '{p.name}' must be a list of numbers, got {v!r}")
        v = [_as_float(p.name, x) for x in v]
        for i, x in enumerate(v):
            _check_range(p, x, f"[{i}]")
    elif p.kind in ("point_list", "points"):
        if not isinstance(v, (list, tuple)) or (p.kind == "point_list" and not v):
            raise ConfigError(f"parameter '{p.name}' must be a non-empty list of [x, y] points, got {v!r}")
        pts = []
        for i, pt in enumerate(v):
            if not isinstance(pt, (list, tuple)) or len(pt) != 2:
                raise ConfigError(f"parameter '{p.name}'[{i}] must be an [x, y] pair, got {pt!r}")
            pts.append([_as_float(f"{p.name}[{i}]", pt[0]), _as_float(f"{p.name}[{i}]", pt[1])])
        v = pts
    if p.choices is not None and v not in p.choices:
        raise ConfigError(f"parameter '{p.name}' = {v!r} is not one of {list(p.choices)}")
    return v


# ---------------------------------------------------------------------------------------------
# documentation (docs/parameters.md and `artforms params` are generated from the specs)


def range_text(p: ParamSpec) -> str:
    """``a, b, c`` for choices, ``[low, high]`` for a range, else ''."""
    if p.choices is not None:
        return ", ".join(map(str, p.choices))
    if p.low is not None or p.high is not None:
        return f"[{p.low if p.low is not None else '-inf'}, {p.high if p.high is not None else 'inf'}]"
    return ""


def markdown_rows(specs: Iterable[ParamSpec], *, arm_ini: bool = False) -> Iterable[str]:
    """A Markdown table of ``specs`` (with an ARM.INI column when ``arm_ini``)."""
    seed_head, seed_rule = (" ARM.INI |", "---|") if arm_ini else ("", "")
    yield f"| parameter | default | unit | range / choices |{seed_head} at run time | description |"
    yield f"|---|---|---|---|{seed_rule}---|---|"
    for p in specs:
        seed = f" {p.arm_ini} |" if arm_ini else ""
        change = "" if p.change is Change.RESTART else p.change.value
        yield (f"| `{p.name}` | `{p.default!r}` | {p.unit} | {range_text(p)} |{seed} {change} "
               f"| {p.description.replace('|', '/')} |")


def describe_line(p: ParamSpec) -> str:
    """One line documenting ``p`` (``artforms params``)."""
    unit = f" [{p.unit}]" if p.unit else ""
    seed = f" (ARM.INI: {p.arm_ini})" if p.arm_ini else ""
    rng = range_text(p)
    rng = f" one of [{rng}]" if p.choices is not None else (f" range {rng}" if rng else "")
    change = {Change.RESTART: "", Change.RUNTIME: " (changeable at run time)",
              Change.READ_ONLY: " (read-only)"}[p.change]
    return f"{p.name}{unit} = {p.default!r}{seed}{rng}{change}: {p.description}"
