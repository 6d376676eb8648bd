"""Atomic result writing (esocbf_gym.io)."""

from __future__ import annotations

import os

import pytest

from esocbf_gym import io as esocbf_io
from esocbf_gym.io import atomic_write_json, atomic_write_text


def test_atomic_write_replaces_and_uses_the_umask_permissions(tmp_path):
    path = tmp_path / "out" / "r.json"
    atomic_write_json(path, {"a": 1})
    atomic_write_text(path, "second")
    assert path.read_text() == "second"
    mask = os.umask(0o022)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600
    assert sorted(p.name for p in path.parent.iterdir()) == ["r.json"]  # no temporary left


def test_a_write_failing_midway_keeps_the_old_file(tmp_path):
    path = tmp_path / "r.txt"
    atomic_write_text(path, "old")

    def half_then_fail(fh):
        fh.write("half of the new")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        esocbf_io._atomic(path, half_then_fail, "w")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.txt"]
