"""Output guarantees: whole or nothing, one run per folder, interrupts, full-resolution summaries.

The process tests run the real console script (``python -m diagrams.cli``) and
signal it as a user would.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from diagrams.outputs import output_dir as od
from diagrams.outputs.output_dir import OutputBusyError, OutputDir, OutputPathError, atomic_write_text, check_output_file, check_output_path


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


# --------------------------------------------------------------------------- #
# check_output_path: refused before any work, in one line, nothing written
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize(
    "given, match",
    [
        ("", "--output is empty"),
        (".", "names a folder by . or .."),
        ("./", "names a folder by . or .."),
        ("..", "names a folder by . or .."),
        ("sub/..", "names a folder by . or .."),
        ("/", "names the root"),
        ("//", "names the root"),
    ],
)
def test_a_target_without_a_name_of_its_own_is_refused_and_no_lock_is_made(tmp_path, monkeypatch, given, match):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    with pytest.raises(OutputPathError, match=match) as info:
        OutputDir(given).open()
    assert "\n" not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"] and list(work.iterdir()) == []  # no ..lock above


def test_the_current_folder_and_its_ancestors_are_refused(tmp_path, monkeypatch):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    for given in (str(work), str(tmp_path / "a"), "../b"):
        with pytest.raises(OutputPathError, match="is the current folder or holds it"):
            OutputDir(given).open()
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["b"]
    with OutputDir("../c") as out:  # a sibling is fine
        out.commit()
    assert (tmp_path / "a" / "c").is_dir()


def test_a_mount_point_is_refused(tmp_path, monkeypatch):
    target = tmp_path / "mnt"
    target.mkdir()
    monkeypatch.setattr(od.os.path, "ismount", lambda p: Path(p) == target)
    with pytest.raises(OutputPathError, match="is a mount point"):
        OutputDir(target).open()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mnt"]


def test_the_name_limit_is_the_file_systems_less_the_staging_name(tmp_path):
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    # the staging folder is ".NAME.tmp-PID-XXXXXXXX": 1 + 5 + 10 (the longest pid) + 1 + 8 characters more
    longest = name_max - 25
    with OutputDir(tmp_path / ("n" * longest)) as out:
        (out.path / "x").write_text("1")
        out.commit()
    assert (tmp_path / ("n" * longest) / "x").read_text() == "1"
    with pytest.raises(OutputPathError, match=rf"its name is {longest + 1} bytes; at most {longest} are allowed here") as info:
        OutputDir(tmp_path / ("m" * (longest + 1))).open()
    assert "characters)'" in str(info.value) and "m" * 50 not in str(info.value)  # the path shortened in its middle
    assert not any(p.name.startswith(".m") for p in tmp_path.iterdir())
    # bytes, not characters: 'é' is two bytes in UTF-8
    with pytest.raises(OutputPathError, match="its name is"):
        check_output_path(tmp_path / ("é" * (longest // 2 + 1)), "--output", staging=25)
    check_output_path(tmp_path / ("é" * (longest // 2)), "--output", staging=25)


def test_a_folder_name_on_the_way_that_is_too_long_is_refused(tmp_path):
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    with pytest.raises(OutputPathError, match=f"the folder name .* is longer than the file system's {name_max} bytes"):
        OutputDir(tmp_path / ("d" * (name_max + 1)) / "run").open()
    assert list(tmp_path.iterdir()) == []


def test_the_path_limit_counts_the_staging_name_the_contents_and_the_nul(tmp_path):
    path_max = os.pathconf(tmp_path, "PC_PATH_MAX")
    base = len(os.fsencode(str(tmp_path))) + 1  # "<tmp>/"
    rest = path_max - 25 - 64 - 1 - base  # the longest absolute path: staging 25, contents 64, the NUL 1
    parts = []
    while rest > 201:
        parts.append("p" * 200)
        rest -= 201
    parts.append("p" * rest)
    longest = Path(tmp_path, *parts)
    n = len(os.fsencode(str(longest)))
    assert n == path_max - 90
    check_output_path(longest, "--output", staging=25, reserve=64)
    over = Path(str(longest) + "q" * (path_max - 90 - n + 1))
    with pytest.raises(OutputPathError, match=rf"its absolute path is {path_max - 89} bytes; at most {path_max - 90} are allowed"):
        check_output_path(over, "--output", staging=25, reserve=64)
    with pytest.raises(OutputPathError, match="its absolute path is"):
        OutputDir(Path(tmp_path, *(["p" * 200] * (path_max // 201 + 1)))).open()
    assert list(tmp_path.iterdir()) == []  # refused before the parents were made


def test_check_output_file_refuses_what_check_output_path_refuses(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    for given, match in [("", "--html is empty"), (".", "names a folder by"), ("/", "names the root"), ("f" * name_max, "its name is")]:
        with pytest.raises(OutputPathError, match=match):
            check_output_file(given, "--html")
    check_output_file("f" * (name_max - 14), "--html")  # ".NAME.XXXXXXXX.tmp": 14 more
    with pytest.raises(OutputPathError, match=f"at most {name_max - 14} are allowed"):
        check_output_file("f" * (name_max - 13), "--html")
    with pytest.raises(OutputPathError, match="names a folder; give a file path"):
        check_output_file("sub/", "--html")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- #
# staging folders: named after their process, and cleaned once it is gone
# --------------------------------------------------------------------------- #
def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_the_staging_folder_is_named_after_its_process(tmp_path):
    with OutputDir(tmp_path / "run") as out:
        assert out.path.parent == tmp_path
        assert out.path.name.startswith(f".run.tmp-{os.getpid()}-")


def test_stale_staging_folders_of_gone_processes_are_removed_under_the_lock(tmp_path):
    dead = tmp_path / f".run.tmp-{_dead_pid()}-abcdefgh"
    legacy = tmp_path / ".run.tmp-k2j4h5g6"  # the older, pid-less form
    alive = tmp_path / ".run.tmp-1-zzzzzzzz"  # pid 1 exists: not ours to remove
    other = tmp_path / f".runs.tmp-{_dead_pid()}-abcdefgh"  # another target's
    for d in (dead, legacy, alive, other):
        d.mkdir()
        (d / "partial.json").write_text("{")
    with OutputDir(tmp_path / "run") as out:
        assert not dead.exists() and not legacy.exists()
        assert alive.is_dir() and other.is_dir()
        out.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([".run.lock", "run", alive.name, other.name])


def test_stale_folders_are_not_touched_while_another_run_holds_the_lock(tmp_path):
    dead = tmp_path / f".run.tmp-{_dead_pid()}-abcdefgh"
    with OutputDir(tmp_path / "run"):
        dead.mkdir()
        with pytest.raises(OutputBusyError):
            OutputDir(tmp_path / "run").open()
        assert dead.is_dir()


# --------------------------------------------------------------------------- #
# staged(): a file meant for inside the target is written into the staging folder
# --------------------------------------------------------------------------- #
def test_a_file_inside_the_target_is_staged_and_arrives_with_the_folder(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with OutputDir(target) as out:
        inside = out.staged(target / "sub" / "replay.html")
        assert inside == out.path / "sub" / "replay.html" and inside.parent.is_dir()
        inside.write_text("replay")
        assert out.staged(tmp_path / "elsewhere.html") is None
        assert out.staged(tmp_path / "runner" / "x.html") is None  # a sibling whose name starts the same
        with pytest.raises(OutputPathError, match="is the --output folder itself"):
            out.staged(target)
        out.commit()
    assert sorted(p.name for p in target.iterdir()) == ["sub"]  # old.txt went with the previous folder
    assert (target / "sub" / "replay.html").read_text() == "replay"


# --------------------------------------------------------------------------- #
# signals during the swap
# --------------------------------------------------------------------------- #
def test_sigterm_and_sighup_are_held_during_the_swap_and_delivered_after(tmp_path, monkeypatch):
    got = []
    previous = {s: signal.signal(s, lambda signum, frame: got.append((signum, (tmp_path / "run" / "new").exists()))) for s in (signal.SIGTERM, signal.SIGHUP)}
    real = od._exchange

    def exchange_and_signal(a, b):
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGHUP)
        assert got == []  # held
        return real(a, b)

    monkeypatch.setattr(od, "_exchange", exchange_and_signal)
    try:
        (tmp_path / "run").mkdir()
        with OutputDir(tmp_path / "run") as out:
            (out.path / "new").write_text("1")
            out.commit()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    assert got[:1] == [(signal.SIGTERM, True)]  # delivered once the new folder was in place
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_an_ignored_signal_stays_ignored_during_the_swap(tmp_path):
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with od._signals_deferred():
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGTERM)
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_sigint_during_the_swap_is_a_keyboard_interrupt_after_it(tmp_path, monkeypatch):
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    real = od._exchange
    monkeypatch.setattr(od, "_exchange", lambda a, b: (os.kill(os.getpid(), signal.SIGINT), real(a, b))[1])
    try:
        (tmp_path / "run").mkdir()
        with pytest.raises(KeyboardInterrupt):
            with OutputDir(tmp_path / "run") as out:
                (out.path / "new").write_text("1")
                out.commit()
        assert out.committed and (tmp_path / "run" / "new").read_text() == "1"
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_folder_written_in_place_may_be_the_current_one_but_not_empty_or_the_root(tmp_path, monkeypatch):
    """``sweep --output`` writes into its folder, not by a swap: '.', the current folder and a mount point are fine."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(od.os.path, "ismount", lambda p: True)
    for given in (".", str(tmp_path), "..", "sub"):
        assert check_output_path(given, "--output", whole=False) == Path(given)
    with pytest.raises(OutputPathError, match="^--output is empty; give a path"):
        check_output_path("", "--output", whole=False)
    with pytest.raises(OutputPathError, match="^--output '/' names the root; give a folder of its own"):
        check_output_path("/", "--output", whole=False)
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    with pytest.raises(OutputPathError, match=rf"its name is {name_max + 1} bytes; at most {name_max} are allowed here \(the file system's {name_max}\)$"):
        check_output_path("s" * (name_max + 1), "--output", whole=False)
    for given in (".", str(tmp_path)):  # replaced whole: refused
        with pytest.raises(OutputPathError):
            check_output_path(given, "--output")
    assert list(tmp_path.iterdir()) == []


def test_a_process_is_alive_unless_the_system_says_it_does_not_exist(monkeypatch):
    assert od._process_alive(os.getpid()) is True
    assert od._process_alive(_dead_pid()) is False

    def not_yours(pid, sig):
        raise PermissionError(1, "Operation not permitted")  # another user's process: it exists

    monkeypatch.setattr(od.os, "kill", not_yours)
    assert od._process_alive(12345) is True


def test_an_output_nested_deeper_than_the_bound_is_refused_before_any_folder_is_made(tmp_path):
    # pathlib's mkdir(parents=True) recurses once per missing folder: 2,000 of them end in RecursionError
    deep = tmp_path.joinpath(*["x"] * 2000)
    with pytest.raises(OutputPathError, match=f"folders deep; at most {od.MAX_OUTPUT_DEPTH - 1} are allowed"):
        check_output_path(deep, "--output", whole=False)
    assert not (tmp_path / "x").exists()
    just = Path("/").joinpath(*["x"] * (od.MAX_OUTPUT_DEPTH - 1))
    assert check_output_path(just, "--output", whole=False) == just
