"""planning.atomic: whole files or the old file, never half of one, and no temp left."""

from __future__ import annotations

import json
import os

import pytest

from planning import atomic, scene_io


def test_writes_create_the_folder_and_leave_no_temporary(tmp_path):
    target = tmp_path / "a" / "b.json"
    atomic.write_json_atomic(target, {"x": [1, 2]})
    assert json.loads(target.read_text()) == {"x": [1, 2]}
    atomic.write_text_atomic(tmp_path / "a" / "c.md", "héllo\n")
    atomic.write_bytes_atomic(tmp_path / "a" / "d.bin", b"\x00\x01")
    assert (tmp_path / "a" / "c.md").read_text(encoding="utf-8") == "héllo\n"
    assert (tmp_path / "a" / "d.bin").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["b.json", "c.md", "d.bin"]


def test_a_failed_rename_keeps_the_old_file_and_removes_the_temporary(tmp_path, monkeypatch):
    target = tmp_path / "keep.json"
    atomic.write_json_atomic(target, {"old": True})

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        atomic.write_json_atomic(target, {"new": True})
    assert json.loads(target.read_text()) == {"old": True}
    assert [p.name for p in tmp_path.iterdir()] == ["keep.json"]


def test_scene_io_re_exports_the_helper():
    assert scene_io.write_json_atomic is atomic.write_json_atomic


def test_files_get_the_umask_permissions_and_a_folder_is_named(tmp_path):
    import pytest

    from planning import atomic
    from planning.atomic import write_json_atomic

    write_json_atomic(tmp_path / "a.json", {"x": 1})
    # what open() would give (the umask read at import), not mkstemp's owner-only 0600
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o666 & ~atomic._UMASK
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError) as exc:
        write_json_atomic(tmp_path / "d", {"x": 1})
    assert exc.value.filename == str(tmp_path / "d")
    assert list((tmp_path / "d").iterdir()) == []  # no temporary file left behind
