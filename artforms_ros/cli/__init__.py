"""The `artforms` command."""

from artforms_ros.cli.main import main

__all__ = ["main"]
