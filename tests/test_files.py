"""Result files are written whole or not at all, with the permissions a plain write would give."""

from __future__ import annotations

import os

import pytest

from dlcc.files import write_text_atomic


def test_atomic_write_replaces_whole_and_keeps_the_umask_permissions(tmp_path):
    path = tmp_path / "result.json"
    path.write_text("old")
    plain = tmp_path / "plain.json"
    plain.write_text("x")  # what open() makes under this process's umask
    write_text_atomic(path, "new ✓")
    assert path.read_text(encoding="utf-8") == "new ✓"
    assert os.stat(path).st_mode & 0o777 == os.stat(plain).st_mode & 0o777
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain.json", "result.json"]  # no temporary file left


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "result.json"
    path.write_text("old")

    with pytest.raises(TypeError):
        write_text_atomic(path, 42)  # type: ignore[arg-type]  (not text: the write fails part-way)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]
