"""Exception and warning types of :mod:`artforms_ros.bags`. Every error derives from
:class:`artforms_ros.core.errors.BagError`; each message names the bag and what to do."""

from __future__ import annotations

from artforms_ros.core.errors import BagError

__all__ = ["BagError", "BagMissingError", "NotABagError", "BagEmptyError", "BagFormatError", "BagCorruptError",
           "BagCRCError", "BagTruncatedError", "BagExistsError", "BagWriteError", "MessageDecodeError",
           "NoSuchTopicError", "AmbiguousTopicError", "JointMismatchError", "BagTruncatedWarning",
           "BagDamagedWarning"]


class BagMissingError(BagError, FileNotFoundError):
    """The bag path does not exist, or a file its metadata lists is missing."""


class NotABagError(BagError):
    """The path is neither a rosbag2 directory nor an MCAP file (bad magic, no bag files)."""


class BagEmptyError(BagError):
    """The bag file holds nothing (zero bytes, or cut off inside the MCAP magic)."""


class BagFormatError(BagError):
    """A bag this package cannot read: unsupported storage, compression or message encoding."""


class BagCorruptError(BagError):
    """A complete bag file whose records do not add up (bad length, unparsable record)."""


class BagCRCError(BagCorruptError):
    """A chunk, data-section or summary CRC does not match: the data was altered on disk."""


class BagTruncatedError(BagError):
    """Raised instead of a BagTruncatedWarning when reading with ``strict=True``."""


class BagExistsError(BagError, FileExistsError):
    """The output bag directory exists already and is not empty."""


class BagWriteError(BagError):
    """A write the BagWriter refuses (closed bag, undeclared topic, bad timestamp or type)."""


class MessageDecodeError(BagError):
    """A message's bytes do not decode as its declared type."""


class NoSuchTopicError(BagError, KeyError):
    """The bag has no topic of the requested name."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class AmbiguousTopicError(BagError):
    """A relative topic name matches several topics (e.g. two namespaced arms); the message lists them."""

    def __init__(self, message: str, candidates: list[str] | None = None):
        super().__init__(message)
        self.candidates = list(candidates or [])


class JointMismatchError(BagError):
    """The joint names in a bag's JointState do not match the arm's (missing or extra joints)."""


class BagTruncatedWarning(UserWarning):
    """A bag file ends early (the writer died); every message that reached the disk was returned."""


class BagDamagedWarning(BagTruncatedWarning):
    """A bag file ends in bytes that are not MCAP (a garbage tail); the intact messages before
    them were returned."""
