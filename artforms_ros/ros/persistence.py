"""A node's periodic save: :func:`autosave` (ROS-free)."""

from __future__ import annotations

from typing import Any, Callable, MutableMapping

__all__ = ["autosave"]


def autosave(save: Callable[[], Any], what: str, counts: MutableMapping[str, int],
             error: Callable[[str], None]) -> bool:
    """A periodic save (``save()``, atomic): counted in ``counts['autosaves']``; a failure (disk
    full, directory gone) goes to ``error`` naming ``what`` and the node keeps running."""
    try:
        save()
    except Exception as e:
        error(f"autosave of {what} failed: {e}")
        return False
    counts["autosaves"] = counts.get("autosaves", 0) + 1
    return True
