"""mheli_sym.fileio.write_atomic: complete files only, no temporary left behind."""

from __future__ import annotations

import os
import stat

import pytest

from mheli_sym.fileio import write_atomic


def test_text_and_bytes_are_written_with_normal_permissions(tmp_path):
    p = write_atomic(tmp_path / "a.txt", "héllo\n")
    assert p.read_text(encoding="utf-8") == "héllo\n"
    write_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask


def test_failure_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "keep.txt"
    write_atomic(target, "old")
    with pytest.raises(TypeError):
        write_atomic(target, 42)  # type: ignore[arg-type]
    assert target.read_text() == "old"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["keep.txt"]


def test_missing_folder_is_an_oserror(tmp_path):
    with pytest.raises(OSError):
        write_atomic(tmp_path / "no" / "such" / "file.txt", "x")
