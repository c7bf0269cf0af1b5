"""Exception types of the ARTFORMS core. Each message says what is wrong and what to do."""

from __future__ import annotations


class ArtformsError(Exception):
    """Base class of every error raised on purpose by artforms_ros."""


class ConfigError(ArtformsError, ValueError):
    """A configuration file or parameter is unknown, mistyped, mis-sized or out of range."""


class MemoryFileError(ArtformsError):
    """A saved CMAC memory is missing, truncated, corrupt, or does not match the expected CMAC."""


class TargetError(ArtformsError, ValueError):
    """A hand-space target is not finite or lies outside the arm's reach."""


class BagError(ArtformsError):
    """A rosbag2/MCAP recording cannot be read or lacks the topics needed."""


class JointStateError(ArtformsError, ValueError):
    """A JointState-like input has the wrong length, unknown names, or non-finite values."""


class HierarchyError(ArtformsError):
    """A node of the hierarchy failed (died, or TASK did not finish), or the run cannot start."""


class OutputDirError(ArtformsError):
    """An output directory already holds a run that a new one would replace (continue it with
    --resume, replace it with --force, or choose another directory)."""
