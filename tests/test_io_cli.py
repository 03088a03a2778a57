"""Problem files, the TOML round trip and the command line contract (docs/design.md §10)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEMS, random_problem, seeds
from hypothesis import given, settings

import forcedist as fd

CORE_FILES = [
    "quadruped_flat.toml",
    "hexapod_tripod_slope.toml",
    "humanoid_double_support.toml",
    "three_finger_grasp.toml",
    "infeasible_stance.toml",
    "box_on_wedge.toml",
]
JSON_KEYS = {
    "kind",
    "status",
    "objective",
    "contacts",
    "forces",
    "margins",
    "utilization",
    "margin_level",
    "mu_required",
    "residual",
    "certificate",
    "reference_point",
    "solver",
    "solve_time_s",
}


def forcedist_cmd() -> list[str]:
    exe = shutil.which("forcedist", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "forcedist.cli"]


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*forcedist_cmd(), *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


@pytest.mark.parametrize("name", CORE_FILES)
def test_problem_files_load_solve_and_round_trip(name, tmp_path):
    problem = fd.load_problem(PROBLEMS / name)
    text = problem.to_toml()
    path = tmp_path / name
    path.write_text(text)
    again = fd.load_problem(path)
    a, b = fd.solve(problem), fd.solve(again)
    assert a.status == b.status
    if a.status == "optimal":
        assert np.allclose(a.forces, b.forces, atol=1e-9)
    assert again.to_toml() == text


@settings(max_examples=30)
@given(seeds)
def test_random_problems_round_trip(seed):
    import tempfile

    problem = random_problem(seed, kinds=("point", "soft_finger", "surface"), bounds=True)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "p.toml"
        path.write_text(problem.to_toml())
        again = fd.load_problem(path)
    assert again.names == problem.names
    assert np.allclose(again.wrench, problem.wrench)
    for c1, c2 in zip(problem.contacts, again.contacts, strict=True):
        assert c1.type == c2.type
        assert np.allclose(c1.position, c2.position) and np.allclose(c1.normal, c2.normal)
        assert c1.fn_max == c2.fn_max and c1.mu == c2.mu


def test_every_problem_file_says_what_it_shows():
    for path in PROBLEMS.glob("*.toml"):
        assert path.read_text().lstrip().startswith("#"), path.name


@pytest.mark.parametrize("name", CORE_FILES)
def test_cli_json_keys_and_exit_code(name):
    out = run("solve", str(PROBLEMS / name), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) >= JSON_KEYS
    assert data["kind"] == "distribution"
    assert data["contacts"] == fd.load_problem(PROBLEMS / name).names
    if data["status"] == "optimal":
        assert len(data["forces"]) == len(data["contacts"])
        assert data["certificate"] is None
    else:
        assert data["status"] == "infeasible"
        assert len(data["certificate"]["y"]) == 6


SHIPPED = sorted(path.name for path in PROBLEMS.glob("*.toml"))
SLOW_TEXT = frozenset({"damper_bladed_disk.toml", "damper_wedge.toml", "thread_m12_sweep.toml"})
"""Files whose solve takes 7-12 s (about 26 s of CI's run): slow-marked here, their families'
text output being covered by the other damper and thread files."""


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TEXT else n for n in SHIPPED],
)
def test_cli_text_mode_on_every_shipped_problem(name):
    """``forcedist solve FILE`` (text, no ``--json``) on every shipped file of every kind:
    the headline first, then a blank line and the status line; the exit code is the one
    :data:`forcedist.cli.EXIT_CODES` gives that status; never a traceback.
    """
    from forcedist.cli import EXIT_CODES

    out = run("solve", str(PROBLEMS / name))
    assert "Traceback" not in out.stderr, out.stderr
    if out.returncode == 2 and "pip install 'forcedist[" in out.stderr:
        pytest.skip(out.stderr.strip())  # a missing extra: one line, exit 2 (§20)
    lines = out.stdout.splitlines()
    assert len(lines) >= 4, out.stdout
    assert lines[0].strip() and not lines[0].startswith(("status:", " ")), lines[0]
    assert lines[1] == ""
    assert lines[2].startswith("status: "), lines[2]
    status = lines[2].removeprefix("status: ").split(" · ")[0]
    assert status in EXIT_CODES
    assert out.returncode == EXIT_CODES[status], (out.returncode, out.stderr)
    if out.returncode:
        assert len(out.stderr.strip().splitlines()) >= 1
        assert out.stderr.strip().splitlines()[-1].startswith(f"forcedist: {PROBLEMS / name}")
    # the family's own block follows; a simulation states its regime and run
    if name.startswith("impact_dimer"):
        assert lines[0].startswith(("resting:", "bouncing:", "jumping:", "drifting:"))
        assert any(line.startswith("regime: ") for line in lines)
        assert any(line.startswith("run: t = ") for line in lines)


def test_cli_check_and_human_output():
    out = run("check", str(PROBLEMS / "three_finger_grasp.toml"))
    assert out.returncode == 0 and "soft_finger" in out.stdout
    out = run("solve", str(PROBLEMS / "hexapod_tripod_slope.toml"), "--objective", "min_friction")
    assert out.returncode == 0 and "μ required: 0.17632" in out.stdout
    # the answer first, in words (docs/design.md §31)
    assert out.stdout.startswith("optimal: the least friction coefficient that holds is μ = ")


BAD = {
    "unknown_key.toml": (
        "kind = 'distribution'\n[body]\nmass = 1.0\nmas = 2.0\n"
        "[[contacts]]\nposition=[0,0,0]\nnormal=[0,0,1]\nmu=0.5\n",
        "body.mas",
    ),
    "zero_normal.toml": (
        "kind = 'distribution'\n[[contacts]]\nname='a'\nposition=[0,0,0]\nnormal=[0,0,0]\nmu=0.5\n",
        "contacts[0].normal",
    ),
    "bad_kind.toml": ("kind = 'distributon'\n", "kind"),
    "bad_toml.toml": ("kind = \n", "file"),
    "bad_objective.toml": (
        "kind = 'distribution'\n[body]\nmass=1\n[objective]\nname='max_fun'\n"
        "[[contacts]]\nposition=[0,0,0]\nnormal=[0,0,1]\nmu=0.5\n",
        "objective.name",
    ),
    "bad_cone.toml": (
        "kind = 'distribution'\n[body]\nmass=1\n[cone]\ntype='pyramid'\nfacets=2\n"
        "[[contacts]]\nposition=[0,0,0]\nnormal=[0,0,1]\nmu=0.5\n",
        "cone.facets",
    ),
    "missing_mu.toml": (
        "kind = 'distribution'\n[[contacts]]\nposition=[0,0,0]\nnormal=[0,0,1]\n",
        "contacts[0].mu",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_cli_bad_input_exits_2_with_one_line_naming_file_and_field(name, tmp_path):
    text, field = BAD[name]
    path = tmp_path / name
    path.write_text(text)
    report = tmp_path / "r.html"
    out = run("solve", str(path), "--json", "--report", str(report))
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert str(path) in lines[0] and field in lines[0]
    assert "Traceback" not in out.stderr
    assert not report.exists()
    with pytest.raises(fd.ProblemFileError) as err:
        fd.load_problem(path)
    assert err.value.field == field or err.value.field.startswith(field)


def test_cli_bad_flags_exit_2():
    out = run("solve", str(PROBLEMS / "quadruped_flat.toml"), "--solver", "nosuch")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "clarabel" in out.stderr
    out = run("solve", str(PROBLEMS / "quadruped_flat.toml"), "--objective", "nosuch")
    assert out.returncode == 2 and "min_norm" in out.stderr
    out = run("solve", str(PROBLEMS / "no_such_file.toml"))
    assert out.returncode == 2 and "no_such_file.toml" in out.stderr
    out = run("solve")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
