"""The command line's trust contract (issue #11; docs/design.md §Command line: exit codes
and outputs): exit codes from the final status, output faults as one line naming the
output, atomic writes that leave no temporary file, pure JSON on stdout, mismatched
solvers and options as bad input.
"""

from __future__ import annotations

import errno
import importlib
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEMS

import forcedist as fd
from forcedist import output
from forcedist.cli import EXIT_CODES, main
from forcedist.solution import STATUSES

QUADRUPED = PROBLEMS / "quadruped_flat.toml"
solve_module = importlib.import_module("forcedist.solve")  # the package's `solve` is the function


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    """``main(argv)`` in this process; exit code, stdout and stderr (file descriptors)."""
    code = main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("forcedist: ")
    return lines[0]


def listing(folder: Path) -> list[str]:
    """Every name in ``folder``, hidden ones included."""
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def problem_file(tmp_path) -> Path:
    """A copy of the quadruped problem in a folder of its own."""
    path = tmp_path / "p.toml"
    shutil.copy(QUADRUPED, path)
    return path


def fake_solution(status: str) -> fd.Solution:
    n = 4
    nan = np.full(n, np.nan)
    return fd.Solution(
        kind="distribution",
        status=status,
        objective="min_norm",
        contacts=["LF", "RF", "LH", "RH"],
        forces=np.full((n, 3), np.nan),
        moments=np.full((n, 3), np.nan),
        margins=nan.copy(),
        utilization=nan.copy(),
        reference_point=np.zeros(3),
        solver="fake",
        solve_time_s=0.0,
        attained_with="fn_max" if status == "not_attained" else None,
        message=f"forced {status} (test)",
    )


# ----- exit codes ------------------------------------------------------------------------
def test_every_status_has_an_exit_code():
    assert set(EXIT_CODES) == set(STATUSES)
    assert {s for s, c in EXIT_CODES.items() if c == 0} == {
        "optimal",
        "infeasible",
        "unbounded",
        "not_attained",
    }
    assert {s for s, c in EXIT_CODES.items() if c == 1} == {"inaccurate", "solver_error"}


@pytest.mark.parametrize("as_json", [False, True])
@pytest.mark.parametrize("status", STATUSES)
def test_exit_code_follows_the_final_status(status, as_json, monkeypatch, capfd):
    monkeypatch.setattr(solve_module, "solve", lambda *a, **k: fake_solution(status))
    code, out, err = run_cli(capfd, "solve", QUADRUPED, *(["--json"] if as_json else []))
    assert code == EXIT_CODES[status]
    if as_json:
        assert json.loads(out)["status"] == status
    else:
        assert f"status: {status}" in out
    if code == 0:
        assert err == ""
    else:  # the result is printed, and one line says why there is no verified answer
        line = one_line(err)
        assert str(QUADRUPED) in line and status in line and "forced" in line


def test_inaccurate_is_exit_1_and_not_attained_is_exit_0(monkeypatch, capfd):
    monkeypatch.setattr(solve_module, "solve", lambda *a, **k: fake_solution("inaccurate"))
    assert run_cli(capfd, "solve", QUADRUPED, "--json")[0] == 1
    monkeypatch.setattr(solve_module, "solve", lambda *a, **k: fake_solution("not_attained"))
    code, out, _ = run_cli(capfd, "solve", QUADRUPED, "--json")
    assert code == 0 and json.loads(out)["attained_with"] == "fn_max"


def test_a_real_solve_exits_0(capfd):
    code, out, err = run_cli(capfd, "solve", QUADRUPED, "--json")
    assert code == 0, err
    assert json.loads(out)["status"] == "optimal"


# ----- output faults ---------------------------------------------------------------------
def _bad_targets(folder: Path) -> dict[str, Path]:
    (folder / "plain_file").write_text("x")
    (folder / "a_dir.html").mkdir()
    return {
        "proc": Path("/proc/forcedist_report.html"),
        "under_a_file": folder / "plain_file" / "r.html",
        "existing_directory": folder / "a_dir.html",
        "unknown_extension": folder / "r.pdf",
        "no_extension": folder / "r",
        "missing_folder": folder / "missing" / "r.html",
    }


@pytest.mark.parametrize("route", ["report", "solve"])
@pytest.mark.parametrize(
    "case",
    [
        "proc",
        "under_a_file",
        "existing_directory",
        "unknown_extension",
        "no_extension",
        "missing_folder",
    ],
)
def test_output_faults_are_exit_2_naming_the_output(case, route, problem_file, capfd):
    if case == "proc" and not Path("/proc").is_dir():
        pytest.skip("no /proc here")
    folder = problem_file.parent
    target = _bad_targets(folder)[case]
    before = listing(folder)
    argv = (
        ["report", problem_file, "-o", target]
        if route == "report"
        else ["solve", problem_file, "--json", "--report", target]
    )
    code, out, err = run_cli(capfd, *argv)
    assert code == 2
    assert out == ""
    line = one_line(err)
    assert line.startswith("forcedist: output: ") and str(target) in line
    assert str(problem_file) not in line  # the problem file is not blamed
    assert listing(folder) == before  # nothing written, no temporary file
    assert problem_file.read_bytes() == QUADRUPED.read_bytes()


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0,
    reason="root writes into read-only folders (see the mocked faults)",
)
def test_a_read_only_folder_is_exit_2(problem_file, tmp_path, capfd):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        code, out, err = run_cli(capfd, "report", problem_file, "-o", folder / "r.html")
        assert code == 2 and out == ""
        line = one_line(err)
        assert line.startswith("forcedist: output: ") and "Permission denied" in line
        assert listing(folder) == []
    finally:
        folder.chmod(0o755)


def _is_temp(fd: int) -> bool:
    try:
        return os.readlink(f"/proc/self/fd/{fd}").endswith(output.TEMP_SUFFIX)
    except OSError:
        return True


def _fail_on_temp(real, exc: OSError):
    """A stand-in for an os function that fails for forcedist's temporary files only."""

    def fake(first, *args, **kwargs):
        if isinstance(first, (str, os.PathLike)) and str(first).endswith(output.TEMP_SUFFIX):
            raise exc
        return real(first, *args, **kwargs)

    return fake


@pytest.mark.parametrize("fault", ["permission", "disk_full_on_write", "disk_full_on_fsync"])
def test_write_faults_are_exit_2_and_leave_nothing(fault, problem_file, monkeypatch, capfd):
    folder = problem_file.parent
    target = folder / "r.svg"
    target.write_bytes(b"old report")
    before = listing(folder)
    written: list[int] = []
    if fault == "permission":
        monkeypatch.setattr(
            os,
            "replace",
            _fail_on_temp(os.replace, PermissionError(errno.EACCES, "Permission denied")),
        )
    elif fault == "disk_full_on_write":
        real_write = os.write

        def full_after_a_little(fd, data):
            if not _is_temp(fd):
                return real_write(fd, data)
            if written:
                raise OSError(errno.ENOSPC, "No space left on device")
            written.append(fd)
            return real_write(fd, bytes(data)[:100])

        monkeypatch.setattr(os, "write", full_after_a_little)
    else:
        monkeypatch.setattr(
            os,
            "fsync",
            lambda fd: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space left on device")),
        )
    code, out, err = run_cli(capfd, "report", problem_file, "-o", target)
    monkeypatch.undo()
    assert code == 2 and out == ""
    assert written or fault != "disk_full_on_write"
    line = one_line(err)
    assert line.startswith("forcedist: output: ") and str(target) in line
    assert ("Permission denied" if fault == "permission" else "No space left") in line
    assert str(problem_file) not in line
    assert listing(folder) == before
    assert target.read_bytes() == b"old report"


def test_output_that_is_the_problem_file_is_refused(tmp_path, capfd):
    problem = tmp_path / "p.html"  # a problem file may have any name
    shutil.copy(QUADRUPED, problem)
    (tmp_path / "sub").mkdir()
    os.symlink(problem, tmp_path / "link.html")
    os.link(problem, tmp_path / "hard.html")
    before = listing(tmp_path)
    for target in (
        problem,
        tmp_path / "sub" / ".." / "p.html",
        tmp_path / "link.html",
        tmp_path / "hard.html",
    ):
        for argv in (["report", problem, "-o", target], ["solve", problem, "--report", target]):
            code, out, err = run_cli(capfd, *argv)
            assert code == 2 and out == ""
            line = one_line(err)
            assert line.startswith("forcedist: output: ") and "input file" in line
        assert problem.read_bytes() == QUADRUPED.read_bytes()
    assert listing(tmp_path) == before


def test_report_p_toml_to_p_toml_keeps_the_problem(problem_file, capfd):
    for argv in (
        ["report", problem_file, "-o", problem_file],
        ["solve", problem_file, "--report", problem_file],
    ):
        code, out, err = run_cli(capfd, *argv)
        assert code == 2 and out == ""
        assert "input file" in one_line(err)
    assert problem_file.read_bytes() == QUADRUPED.read_bytes()
    assert listing(problem_file.parent) == ["p.toml"]


def test_a_good_report_leaves_only_the_report(problem_file, capfd):
    folder = problem_file.parent
    code, out, err = run_cli(capfd, "report", problem_file, "-o", folder / "r.svg")
    assert code == 0, err
    assert out.strip() == f"wrote {folder / 'r.svg'}"
    assert listing(folder) == ["p.toml", "r.svg"]
    assert (folder / "r.svg").read_bytes().lstrip().startswith(b"<?xml")


# ----- atomic writes ---------------------------------------------------------------------
def test_atomic_write_replaces_and_respects_the_umask(tmp_path):
    target = tmp_path / "a.html"
    target.write_text("old")
    old_mask = os.umask(0o027)
    try:
        output.atomic_write(target, b"new")
    finally:
        os.umask(old_mask)
    assert target.read_bytes() == b"new"
    assert target.stat().st_mode & 0o777 == 0o640
    assert listing(tmp_path) == ["a.html"]


def test_a_stale_temporary_file_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "a.html"
    stale = output.temp_path(target)
    assert stale.name == ".a.html.forcedist-tmp"
    stale.write_bytes(b"half a report from a killed run")
    output.atomic_write(target, b"complete")
    assert target.read_bytes() == b"complete"
    assert listing(tmp_path) == ["a.html"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_or_symlink_in_the_temporary_name_is_removed_without_blocking(tmp_path):
    target = tmp_path / "a.html"
    os.mkfifo(output.temp_path(target))
    output.atomic_write(target, b"one")
    os.symlink(tmp_path / "elsewhere", output.temp_path(target))
    output.atomic_write(target, b"two")
    assert target.read_bytes() == b"two"
    assert listing(tmp_path) == ["a.html"]


def test_a_temporary_file_of_a_killed_process_is_cleaned_up(tmp_path):
    """A writer killed between writing and renaming leaves its temporary file; the next
    write removes it (and the check before a run, too).
    """
    target = tmp_path / "a.svg"
    script = (
        "import os, signal, sys\n"
        "from forcedist import output\n"
        "os.replace = lambda *a: os.kill(os.getpid(), signal.SIGKILL)\n"
        "output.atomic_write(sys.argv[1], b'never renamed')\n"
    )
    run = subprocess.run([sys.executable, "-c", script, str(target)], timeout=120)
    assert run.returncode == -signal.SIGKILL
    assert listing(tmp_path) == [".a.svg.forcedist-tmp"]
    output.check_target(target, (".svg",))
    assert listing(tmp_path) == []
    subprocess.run([sys.executable, "-c", script, str(target)], timeout=120)
    output.atomic_write(target, b"<svg/>")
    assert listing(tmp_path) == ["a.svg"]


@pytest.mark.skipif(output.fcntl is None, reason="no POSIX file locks")
def test_a_temporary_file_held_by_a_live_writer_is_left_alone(tmp_path):
    import fcntl

    target = tmp_path / "a.html"
    tmp = output.temp_path(target)
    tmp.write_bytes(b"being written")
    with open(tmp, "rb") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(output.OutputError, match="being written by another process"):
            output.atomic_write(target, b"second writer")
        with pytest.raises(output.OutputError, match="being written by another process"):
            output.check_target(target, (".html",))
    assert tmp.read_bytes() == b"being written"
    assert not target.exists()
    output.atomic_write(target, b"after the other writer")  # its lock is gone: stale
    assert listing(tmp_path) == ["a.html"]


def test_a_failed_write_keeps_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "a.png"
    target.write_bytes(b"old")
    monkeypatch.setattr(
        os, "replace", _fail_on_temp(os.replace, OSError(errno.ENOSPC, "No space left on device"))
    )
    with pytest.raises(output.OutputError) as err:
        output.atomic_write(target, b"new")
    assert err.value.field == "output" and err.value.path == str(target)
    assert isinstance(err.value, fd.InputError)
    assert target.read_bytes() == b"old"
    assert listing(tmp_path) == ["a.png"]


def test_an_interrupted_write_leaves_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "a.png"

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        output.atomic_write(target, b"new")
    assert listing(tmp_path) == []


# ----- solver banners --------------------------------------------------------------------
def test_banners_from_python_and_c_do_not_reach_stdout(monkeypatch, capfd):
    import ctypes

    real = solve_module.solve

    def noisy(*args, **kwargs):
        os.write(1, b"Running FakeSolver 1.0 (fd 1)\n")
        print("python banner")
        ctypes.CDLL(None).printf(b"C stdio banner\n")  # buffered by C stdio
        return real(*args, **kwargs)

    monkeypatch.setattr(solve_module, "solve", noisy)
    code, out, err = run_cli(capfd, "solve", QUADRUPED, "--json")
    assert code == 0
    assert out.startswith("{") and out.count("\n") == 1
    assert json.loads(out)["status"] == "optimal"
    for banner in ("Running FakeSolver", "python banner", "C stdio banner"):
        assert banner in err and banner not in out
    code, out, _ = run_cli(capfd, "solve", QUADRUPED)  # stdout works again afterwards
    assert code == 0 and out.startswith("optimal: ") and "status: optimal" in out


NOISY_SOLVE = """
import ctypes, importlib, sys
mod = importlib.import_module("forcedist.solve")
real = mod.solve
def noisy(*args, **kwargs):
    ctypes.CDLL(None).printf(b"C stdio banner\\n")
    return real(*args, **kwargs)
mod.solve = noisy
from forcedist.cli import main
raise SystemExit(main(sys.argv[1:]))
"""


def test_c_stdio_banner_is_flushed_to_stderr_before_stdout_returns():
    """C stdio buffers a banner printed to a file or pipe; unflushed, it would reach the
    real stdout at exit, after the JSON (Python's own -u mode hides this: it is off).
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    run = subprocess.run(
        [sys.executable, "-c", NOISY_SOLVE, "solve", str(QUADRUPED), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["status"] == "optimal"
    assert "C stdio banner" in run.stderr and "banner" not in run.stdout


def _cvxpy_has(solver: str) -> bool:
    try:
        import cvxpy
    except ImportError:
        return False
    return solver in cvxpy.installed_solvers()


@pytest.mark.skipif(not _cvxpy_has("HIGHS"), reason="cvxpy has no HiGHS here")
def test_highs_banner_stays_off_json_stdout():
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "forcedist.cli",
            "solve",
            str(QUADRUPED),
            "--cone",
            "pyramid",
            "--solver",
            "cvxpy:HIGHS",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("{")
    assert json.loads(run.stdout)["solver"] == "cvxpy:HIGHS"
    # HiGHS's banner ("Running HiGHS ..."), where its version prints one (highspy 1.16.0
    # does, 1.16.1 does not), goes to stderr, never into the JSON on stdout
    assert "Running HiGHS" not in run.stdout


# ----- solver and option mismatches --------------------------------------------------------
MISMATCHES = [
    ("cvxpy:OSQP", [], "OSQP"),  # a QP solver and second-order cones
    ("qpsolvers", [], "qpsolvers"),  # the same on the qpsolvers route
    ("cvxpy:SCIPY", ["--cone", "pyramid"], "SCIPY"),  # an LP solver and a quadratic objective
]


def _installed(solver: str) -> bool:
    base, _, inner = solver.partition(":")
    if base == "cvxpy":
        return _cvxpy_has(inner)
    import importlib.util

    return importlib.util.find_spec(base) is not None


@pytest.mark.parametrize(("solver", "extra", "named"), MISMATCHES)
def test_a_solver_that_cannot_take_the_program_is_exit_2(solver, extra, named, capfd):
    if not _installed(solver):
        pytest.skip(f"{solver} not installed")
    code, out, err = run_cli(capfd, "solve", QUADRUPED, "--solver", solver, "--json", *extra)
    assert code == 2 and out == ""
    line = one_line(err)
    assert "--solver" in line and named in line


@pytest.mark.parametrize("args", [[], ["--set", "check=true", "--solver", "qpsolvers"]])
def test_solver_on_a_fixture_must_apply(args, capfd):
    argv = ["solve", PROBLEMS / "fixture_321.toml", "--json", *(args or ["--solver", "clarabel"])]
    if "qpsolvers" in args and not _installed("qpsolvers"):
        pytest.skip("qpsolvers not installed")
    code, out, err = run_cli(capfd, *argv)
    assert code == 2 and out == ""
    assert "--solver" in one_line(err)


@pytest.mark.parametrize("repeat", ["0", "-1"])
def test_bench_repeat_below_1_is_exit_2(repeat, capfd):
    code, out, err = run_cli(capfd, "bench", "--repeat", repeat)
    assert code == 2 and out == ""
    line = one_line(err)
    assert "--repeat" in line and "at least 1" in line


def test_run_bench_refuses_repeat_below_1():
    from forcedist.bench import run_bench

    for bad in (0, -3, 1.5, True):
        with pytest.raises(fd.InputError) as err:
            run_bench(repeat=bad)
        assert err.value.field == "repeat"
