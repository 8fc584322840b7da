"""A wheel installed in a fresh virtual environment runs ``foldwing`` from its package data."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    """(python of a temp venv with the wheel installed, a work folder outside the repo, the
    wheel, the build's verbose log). The dependencies come from this environment's
    site-packages through a .pth path line (which is not processed as a site dir, so this
    environment's editable install stays out)."""
    d = tmp_path_factory.mktemp("wheel")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-v", "-w",
                            str(d / "dist"), str(REPO)], check=True, timeout=300,
                           capture_output=True, text=True)
    (whl,) = (d / "dist").glob("foldwing_cosim-*.whl")
    venv.create(d / "env", with_pip=True)
    py = d / "env" / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                           "['purelib'])"], capture_output=True, text=True, check=True).stdout
    deps = sysconfig.get_paths()["purelib"]
    (Path(site.strip()) / "zz_deps.pth").write_text(deps + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(whl)],
                   check=True, timeout=300, capture_output=True)
    work = d / "work"
    work.mkdir()
    return py, work, whl, build.stdout + build.stderr


def _run(args, cwd, timeout=120):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=env)


@pytest.mark.slow
def test_wheel_ships_cases_templates_license_and_types(wheel_env):
    _, _, whl, _ = wheel_env
    names = set(zipfile.ZipFile(whl).namelist())
    for name in ("orchestrator/paper_cases/study.yaml", "orchestrator/paper_cases/reference.yaml",
                 "orchestrator/paper_cases/paper_wing.yaml",
                 "orchestrator/paper_cases/synchronous_40.yaml",
                 "orchestrator/app/templates/report.html.j2", "orchestrator/py.typed",
                 "udf_templates/motion.c.j2", "udf_templates/openfoam/Allrun.j2",
                 "udf_templates/openfoam/blockMeshDict.j2", "orchestrator/peers/analytic_peer.c"):
        assert name in names, name
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    meta = zipfile.ZipFile(whl).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "License-Expression: MIT" in meta and "Classifier: Typing :: Typed" in meta


def test_wheel_builds_without_setuptools_warnings(wheel_env):
    """Every data folder is a declared package: setuptools says nothing about folders it
    "would ignore" (the build's own output, pip -v)."""
    *_, log = wheel_env
    assert "Running setup.py" in log or "bdist_wheel" in log or "building" in log.lower()
    for text in ("would be ignored", "is absent from the `packages`", "SetuptoolsDeprecation"):
        assert text not in log, [line for line in log.splitlines() if text in line][:3]


@pytest.mark.slow
def test_installed_package_finds_its_paper_cases(wheel_env):
    py, work, _, _ = wheel_env
    proc = _run([str(py), "-c", "import orchestrator.app.reproduce as r, orchestrator as o; "
                 "print(o.__file__); print(r.paper_dir()); "
                 "from orchestrator.io.spec import load_cases; "
                 "print(len(load_cases(r.paper_dir() / 'study.yaml')))"], work)
    assert proc.returncode == 0, proc.stderr
    pkg, cases, n = proc.stdout.split()
    assert str(REPO) not in pkg and Path(cases).is_relative_to(Path(pkg).parent)
    assert Path(cases).name == "paper_cases" and n == "15"
    help_ = _run([str(py.parent / "foldwing"), "reproduce", "--help"], work)
    assert help_.returncode == 0 and "(default: 2)" in help_.stdout


def tour_lines(readme: Path = REPO / "README.md") -> list[str]:
    """The commands of the README's tour: its first ``bash`` block, comments and the
    activation line left out."""
    text = readme.read_text()
    block = text[text.index("## 5-minute tour"):].split("```bash\n", 1)[1].split("```", 1)[0]
    lines = [line.split("  #", 1)[0].strip() for line in block.splitlines()]
    return [line for line in lines if line and not line.startswith((".", "#"))]


#: tour lines that exit non-zero on a fresh machine, with the code the README gives them
#: (none: the Fluent and OpenFOAM lines read the shipped samples)
FRESH_MACHINE_CODES: dict[str, int] = {}


@pytest.mark.slow
def test_every_tour_command_runs_in_a_fresh_copy_of_the_repository(wheel_env, tmp_path):
    """The README's tour, line by line and in order, from the installed wheel in a copy of the
    repository's tracked files (the shipped samples included): each line exits 0 or with the
    code the README documents for it on a machine without Fluent results, and says why in one
    line (no traceback); the ``ingest`` lines read the shipped samples and store every case.
    The tour's ``reproduce`` is the wheel's end-to-end check: Table 3 of
    15 certified rows, the figures, the Fluent folders (``check_study``)."""
    import shlex

    py, _, _, _ = wheel_env
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                           check=True).stdout.decode().split("\0")
    copy = tmp_path / "repo"
    for name in filter(None, files):
        src = REPO / name
        if src.is_file():
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            (copy / name).write_bytes(src.read_bytes())
    lines = tour_lines(copy / "README.md")
    assert len(lines) >= 20 and lines[0].startswith("foldwing validate")
    assert all(line.startswith("foldwing ") for line in lines), lines
    for prefix in FRESH_MACHINE_CODES:
        assert any(line.startswith(prefix) for line in lines), prefix
    # what `make` runs after installing: the kernels compiled once, not in every process
    warm = _run([str(py.parent / "foldwing"), "warmup"], copy, timeout=1200)
    assert warm.returncode == 0 and "batch kernels ready" in warm.stdout, warm.stderr[-2000:]
    outputs = {}
    for line in lines:
        argv = shlex.split(line)
        proc = _run([str(py.parent / "foldwing"), *argv[1:]], copy, timeout=1200)
        want = next((c for p, c in FRESH_MACHINE_CODES.items() if line.startswith(p)), 0)
        assert proc.returncode == want, (line, proc.returncode, proc.stderr[-2000:])
        assert "Traceback" not in proc.stderr, (line, proc.stderr[-2000:])
        if want:
            assert proc.stderr.strip(), line   # says why
        outputs[line] = proc.stdout
    for sample in ("fluent", "openfoam"):
        ingest = next(line for line in lines if f"ingest cases/samples/{sample}" in line)
        assert "incomplete" not in outputs[ingest] and "written to" in outputs[ingest], ingest
    from .test_reproduce import check_study

    reproduce = next(line for line in lines if line.startswith("foldwing reproduce"))
    check_study(copy / shlex.split(reproduce)[-1], outputs[reproduce])
