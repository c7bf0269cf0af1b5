"""core.paths: a shipped configuration found by name (with or without .yaml) or as a path, a
missing one named with where it was looked for, and the atomic text write."""

import os

import pytest

from artforms_ros.core.errors import ConfigError
from artforms_ros.core.paths import DEFAULT_CONFIG, config_file, share_dirs, write_text_atomic


def test_a_shipped_configuration_is_found_by_name_with_or_without_the_suffix(tmp_path):
    p = config_file(DEFAULT_CONFIG)
    assert p.is_file() and p.name == DEFAULT_CONFIG
    assert config_file(DEFAULT_CONFIG.removesuffix(".yaml")) == p
    own = tmp_path / "mine.yaml"
    own.write_text("artforms: {}\n")
    assert config_file(own) == own                       # a path that exists wins over the shipped names


def test_a_missing_configuration_names_where_it_was_looked_for():
    with pytest.raises(ConfigError, match="not found") as e:
        config_file("no_such_arm")
    assert all(str(d / "config") in str(e.value) for d in share_dirs())


def test_the_atomic_write_replaces_the_file_whole_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "out.txt"
    write_text_atomic(target, "first")
    write_text_atomic(target, "second")
    assert target.read_text() == "second"
    assert os.listdir(target.parent) == ["out.txt"]
