"""files.py: the one atomic writer and the checks made before any work."""

import os

import pytest

from encspeed_cli.errors import InputError
from encspeed_cli.base.files import atomic_output, check_writable, kind_for, write_text


def test_whole_file_or_nothing(tmp_path):
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_output(str(path), mode="w") as f:
            f.write("half of the new")
            raise RuntimeError("killed halfway")
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["out.txt"]
    write_text(str(path), "new")
    assert path.read_text() == "new" and os.listdir(tmp_path) == ["out.txt"]


def test_libraries_get_the_temporary_path(tmp_path):
    path = tmp_path / "lib.bin"
    with atomic_output(str(path), mode=None) as tmp:
        assert os.path.dirname(tmp) == str(tmp_path) and tmp.endswith(".bin") and tmp != str(path)
        with open(tmp, "wb") as f:  # as h5py or matplotlib would
            f.write(b"x")
        assert not path.exists()
    assert path.read_bytes() == b"x"


def test_permissions_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        write_text(str(tmp_path / "p.txt"), "x")
    finally:
        os.umask(old)
    assert oct(os.stat(tmp_path / "p.txt").st_mode & 0o777) == oct(0o644)


def test_checks_before_work(tmp_path):
    existing = tmp_path / "e.csv"
    existing.write_text("x")
    with pytest.raises(InputError, match="force=True"):
        check_writable([str(existing)], force=False)
    check_writable([str(existing), None], force=True)
    with pytest.raises(InputError, match="is a folder"):
        check_writable([str(tmp_path)], force=True)
    with pytest.raises(InputError, match="does not exist"):
        check_writable([str(tmp_path / "no" / "x.csv")], force=False)
    assert kind_for("A.JSON", {".json": "json"}) == "json"
    with pytest.raises(InputError, match="unknown output extension '.xml'; use .json"):
        kind_for("a.xml", {".json": "json"})


def test_outputs_written_together_appear_together(tmp_path):
    """A failure after some outputs are written leaves none of them, and the files already
    there as they were; a success renames them all, in the order written."""
    from encspeed_cli.base.files import together, write_text

    series, report = tmp_path / "s.csv", tmp_path / "o.json"
    series.write_text("old series")
    report.write_text("old report")
    with pytest.raises(OSError):
        with together():
            write_text(str(series), "new series")
            assert series.read_text() == "old series"  # not yet in place
            write_text(str(tmp_path / "missing" / "o.json"), "x")  # its folder is gone
    assert series.read_text() == "old series" and report.read_text() == "old report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.json", "s.csv"]
    with together():
        write_text(str(series), "new series")
        write_text(str(report), "new report")
        assert report.read_text() == "old report"
    assert series.read_text() == "new series" and report.read_text() == "new report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.json", "s.csv"]
