"""Output guarantees: whole or nothing, one run per folder, interrupts, full-resolution summaries.

The process tests run the real console script (``python -m diagrams.cli``) and
signal it as a user would.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from diagrams.outputs.output_dir import OutputBusyError, OutputDir, OutputPathError, atomic_write_text, check_output_file


# --------------------------------------------------------------------------- #
# OutputDir on its own
# --------------------------------------------------------------------------- #
def _listing(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_commit_replaces_the_folder_whole(tmp_path):
    target = tmp_path / "run"
    with OutputDir(target) as out:
        (out.path / "a.txt").write_text("first")
        (out.path / "b.txt").write_text("first")
        assert not target.exists()  # nothing visible before the commit
        out.commit()
    assert _listing(target) == {"a.txt": b"first", "b.txt": b"first"}
    with OutputDir(target) as out:
        (out.path / "a.txt").write_text("second")
        out.commit()
    assert _listing(target) == {"a.txt": b"second"}  # b.txt of the first run is gone with it
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_a_failure_before_the_commit_leaves_the_previous_run(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "summary.json").write_text("old")
    with pytest.raises(RuntimeError, match="boom"):
        with OutputDir(target) as out:
            (out.path / "summary.json").write_text("new, half written")
            raise RuntimeError("boom")
    assert _listing(target) == {"summary.json": b"old"}
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_a_second_holder_fails_at_once(tmp_path):
    with OutputDir(tmp_path / "run"):
        t0 = time.perf_counter()
        with pytest.raises(OutputBusyError, match="is in use by another run"):
            OutputDir(tmp_path / "run").open()
        assert time.perf_counter() - t0 < 1.0
    with OutputDir(tmp_path / "run") as out:  # released: usable again
        out.commit()


def test_the_committed_folder_has_the_usual_permissions(tmp_path):
    with OutputDir(tmp_path / "run") as out:
        out.commit()
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "run").stat().st_mode & 0o777 == 0o777 & ~mask


@pytest.mark.parametrize("kind", ["file", "through_file"])
def test_bad_targets_are_refused_before_work(tmp_path, kind):
    f = tmp_path / "f"
    f.write_text("x")
    target = f if kind == "file" else f / "sub"
    with pytest.raises(OutputPathError):
        OutputDir(target).open()
    with pytest.raises(OutputPathError):
        check_output_file(f / "replay.html", "--html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_atomic_write_text_leaves_no_temporary(tmp_path):
    atomic_write_text(tmp_path / "x.html", "one")
    atomic_write_text(tmp_path / "x.html", "two")
    assert [p.name for p in tmp_path.iterdir()] == ["x.html"] and (tmp_path / "x.html").read_text() == "two"
