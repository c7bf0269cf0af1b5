"""Where the shipped configuration files are: a ROS distribution's share directory (colcon
install), the venv's share directory (pip install), or the source checkout."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from artforms_ros.core.errors import ConfigError

PACKAGE = "artforms_ros"


def share_dirs() -> list[Path]:
    dirs: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory(PACKAGE)))
    except Exception:  # not on a ROS distribution / not colcon-installed
        pass
    dirs.append(Path(sys.prefix) / "share" / PACKAGE)
    dirs.append(Path(__file__).resolve().parents[2])  # source checkout / editable install
    return dirs


def config_file(name: str | Path) -> Path:
    """Resolve a config file given as a path or as a name shipped in config/."""
    p = Path(name)
    if p.is_file():
        return p
    for d in share_dirs():
        for cand in (d / "config" / p.name, d / "config" / f"{p.name}.yaml"):
            if cand.is_file():
                return cand
    raise ConfigError(f"configuration {str(name)!r} not found as a file nor in "
                      f"{[str(d / 'config') for d in share_dirs()]}")


DEFAULT_CONFIG = "seed_3joint_chained.yaml"


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


#: the memories a planner keeps beside its LTM file, by tag (``memory.<tag>.npz`` beside
#: ``memory.npz``): the K-CMAC (the learned constraint field), ARTFORMS-1's inhibitor (the seed's
#: cmac_name.* files) and repeller (its EXAMPLE.REP), the adaptive critic's forward model and
#: confidence
MEMORY_SIDECARS = ("kfield", "inhibitor", "repeller", "forward", "confidence")


def beside_memory(memory_path: str | Path, tag: str) -> Path:
    """The file of the memory ``tag`` (one of MEMORY_SIDECARS) kept beside the LTM file
    ``memory_path``: its stem, ``.tag``, its suffix."""
    if tag not in MEMORY_SIDECARS:
        raise ValueError(f"unknown memory {tag!r}; the memories kept beside an LTM file are {MEMORY_SIDECARS}")
    p = Path(memory_path)
    return p.with_name(p.stem + "." + tag + p.suffix)
