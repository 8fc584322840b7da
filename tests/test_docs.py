"""The Python blocks of docs/api.md run, in order, in the repository root."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def test_api_page_runs(monkeypatch, capsys):
    text = (REPO / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(REPO)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/api.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "kg*m^2" in out and "deployed" in out and " rad" in out


# Built by concatenation so that this file does not match itself.
_FOREIGN = re.compile("|".join([r"\.\./" + "shared", "shared/" + "reference", "DESIGN" + r"\.md",
                                "DESIGN" + " section", r"\b[Ii]ssue" + r" [0-9]+",
                                "/" + "work/", "/" + "home/"]))


def test_readme_docs_and_code_cite_only_what_the_repository_holds():
    """No pointer to design notes outside the repository, to issue numbers or to an absolute
    path of a machine, in the README, docs/, the shipped code and templates, and the tests."""
    files = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    for folder in ("orchestrator", "surrogate", "udf_templates", "bench", "tests"):
        files += [p for p in sorted((REPO / folder).rglob("*"))
                  if p.suffix in (".py", ".md", ".j2", ".c", ".h", ".sh") and p.is_file()]
    assert len(files) > 50
    hits = [f"{p.relative_to(REPO)}:{i}: {line.strip()[:80]}"
            for p in files for i, line in enumerate(p.read_text().splitlines(), 1)
            if _FOREIGN.search(line)]
    assert not hits, "\n".join(hits)


def _anchors(md: Path) -> set[str]:
    return {_slug(h) for h in re.findall(r"^#+ (.+)$", md.read_text(), flags=re.M)}


def test_links_of_the_readme_and_docs_resolve():
    """Every relative link of README.md and docs/*.md names a file that exists and, with an
    ``#anchor``, a heading of that Markdown file."""
    broken, n = [], 0
    for md in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)\s]+)\)", md.read_text()):
            if target.startswith(("http://", "https://", "mailto:")):
                continue
            n += 1
            path, _, anchor = target.partition("#")
            dest = (md.parent / path).resolve() if path else md
            if not dest.exists():
                broken.append(f"{md.name}: {target}")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                broken.append(f"{md.name}: {target} (no such heading)")
    assert n >= 20 and not broken, broken


def test_gitignore_covers_every_output_of_the_readme_tour():
    import shutil
    import subprocess

    import pytest

    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    tour = (REPO / "README.md").read_text().split("## 5-minute tour", 1)[1].split("```")[1]
    outs = re.findall(r"--out (\S+)", tour)
    assert len(outs) >= 12 and "fluent-cases" in outs and "polar.csv" in outs
    outs += ["calibrated.h5", "reproduce-out"]   # beside calibrated.yaml; `make reproduce`
    for out in outs:
        path = out if "." in out else out + "/"   # a folder
        proc = subprocess.run(["git", "check-ignore", "-q", path], cwd=REPO)
        assert proc.returncode == 0, f"{out} is not ignored by .gitignore"


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _table_after(text: str, header_start: str) -> list[list[str]]:
    block = text.split(header_start, 1)[1].split("\n\n", 1)[0]
    rows = [r.strip().strip("|").split("|") for r in block.splitlines()[1:]]
    return [[c.strip() for c in r] for r in rows if not set("".join(r)) <= set("-: ")]


def test_readme_start_here_answer_agrees_with_the_measured_table():
    """The answer table at the top quotes the per-mode minima of the two-law Table 3 in the
    findings section (first value of each cell: the default law): same numbers, best mode = the
    smallest, the paper's choice = the paper's smallest (the cell's last value)."""
    from orchestrator.app.table3_laws import answer_table

    text = (REPO / "README.md").read_text()
    assert answer_table() in text
    top = _table_after(text, "| V [m/s] | best mode |")
    measured = {r[0]: r for r in _table_after(text, "| V [m/s] | synchronous | nonfixed-first "
                                              "| fixed-first | optimal mode")}
    assert [r[0] for r in top] == ["10", "20", "30", "40", "50"]
    modes = ("synchronous", "nonfixed-first", "fixed-first")
    for v, best, its, sync, nonfixed, fixed, paper in top:
        ours = {m: float(measured[v][i + 1].split(" / ")[0]) for i, m in enumerate(modes)}
        theirs = {m: float(x) for m in modes
                  if (x := measured[v][modes.index(m) + 1].split(" / ")[2]) != "-"}
        assert best == min(ours, key=ours.get)
        assert float(its.split(" at ")[0]) == ours[best]
        assert (float(sync), float(nonfixed), float(fixed)) == tuple(ours[m] for m in modes)
        choice = min(theirs, key=theirs.get)
        assert paper == f"{choice}, {theirs[choice]:g}"


def _setup_bench():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_setup", REPO / "bench" / "setup.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_setup_figures_are_the_recorded_ones():
    """The README's set-up paragraph (times, test counts) is the one ``bench/setup.py``
    renders from its committed record, and the record is a whole measurement."""
    bench = _setup_bench()
    record = bench.read_record()
    assert set(record["steps"]) >= {"install", "reproduce", "test_fast"}
    assert all(step["wall_s"] > 0 for step in record["steps"].values())
    assert bench.readme_block(record) in (REPO / "README.md").read_text()


#: speed and test-count phrases; the README has them only in the generated set-up block
SPEED_FIGURE = re.compile(
    r"(?x)\b\d[\d.,]*\s?(?:s|min|minutes?|hours?|ms|us)\s+(?:wall|of\s+CPU|CPU)\b"
    r"|\bCPU[- ](?:s|seconds|minutes|min)\b"
    r"|\b\d[\d.]*x\s+(?:faster|slower|the\s+samples)"
    r"|\b(?:us|ms)\s+per\s+(?:call|step|lane-step|state|deployment|run)\b"
    r"|\b\d[\d,]*\s+tests\b|\bsamples\s+per\s+second\b|\bspeed-up\b")


def test_readme_quotes_speed_only_from_the_record():
    """Outside the generated set-up block the README quotes no speed figure or test count
    (they live in docs/performance.md, with the bench that measured each); the pattern does
    find the ones the README used to carry."""
    bench = _setup_bench()
    text = (REPO / "README.md").read_text()
    start, stop = text.index(bench.BEGIN), text.index(bench.END)
    found = SPEED_FIGURE.findall(text[:start] + text[stop:])
    assert found == [], found
    assert len(SPEED_FIGURE.findall(bench.setup_paragraph(bench.read_record()))) >= 2
    for old in ("measured 74 s wall", "ran the 1008 sample cases in 513 s wall",
                "15.8x faster per call", "1.2 us per lane-step", "924 tests", "68 CPU-s"):
        assert SPEED_FIGURE.search(old), old


@pytest.mark.slow
def test_recorded_test_counts_are_the_collected_ones():
    """The test counts of the set-up record (fast tier and whole suite) are within 10 % of
    what pytest collects now."""
    import sys

    bench = _setup_bench()
    counts = bench.read_record()["tests"]
    for tier, marker in (("fast", "not slow"), ("all", None)):
        n = bench.collected(REPO, sys.executable, marker)
        assert abs(counts[tier] - n) <= 0.1 * n, (tier, counts[tier], n)


def test_screenshot_script_writes_beside_the_report_unless_told(tmp_path):
    """docs/screenshot.sh never replaces the committed screenshot by default: without OUT.png
    the image goes to REPORT_DIR/screenshot.png (a stand-in chromium writes the file)."""
    import os
    import subprocess

    fake = tmp_path / "bin" / "chromium"
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\nfor a; do case $a in --screenshot=*) '
                    'printf png > "${a#--screenshot=}";; esac; done\n')
    fake.chmod(0o755)
    report = tmp_path / "rep"
    report.mkdir()
    (report / "index.html").write_text("<html></html>")
    committed = REPO / "docs" / "report-screenshot.png"
    before = committed.read_bytes()
    env = {**os.environ, "PATH": f"{fake.parent}:{os.environ['PATH']}"}
    p = subprocess.run(["bash", str(REPO / "docs" / "screenshot.sh"), str(report)], env=env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == str(report / "screenshot.png")
    assert (report / "screenshot.png").read_bytes() == b"png"
    assert committed.read_bytes() == before


def test_api_page_xarray_block_skips_without_its_engine(monkeypatch, capsys):
    """The xarray snippet of docs/api.md checks for the h5netcdf engine too: with xarray
    importable but no h5netcdf it prints nothing instead of failing."""
    import sys
    import types

    text = (REPO / "docs" / "api.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S)
                if "xr.open_dataset" in b]
    monkeypatch.setitem(sys.modules, "xarray", types.ModuleType("xarray"))
    monkeypatch.setitem(sys.modules, "h5netcdf", None)     # import h5netcdf -> ImportError
    exec(compile(block, "docs/api.md", "exec"), {"out": "x.h5", "case": None})
    assert capsys.readouterr().out == ""


def _schema_section(title: str) -> str:
    text = (REPO / "docs" / "hdf5-schema.md").read_text()
    part = text[text.index(f"### `{title}"):]
    return part[:part.index("\n### ", 1)] if "\n### " in part[1:] else part


def test_schema_page_lists_every_member_of_the_study_groups(tmp_path):
    """docs/hdf5-schema.md lists every attribute and dataset that ``ingest`` of an OpenFOAM
    tree writes (walked in a real file: the shipped sample), and every output, cost and
    dataset of ``/uncertainty`` and ``/design`` (their writers' constants)."""
    import h5py

    from orchestrator.app.design import COSTS
    from orchestrator.app.uncertainty import OUTPUTS
    from orchestrator.app.uncertainty_io import SOBOL_OUTPUTS
    from orchestrator.cli import main

    out = tmp_path / "of.h5"
    assert main(["-q", "ingest", str(REPO / "cases" / "samples" / "openfoam"), "--out",
                 str(out)]) == 0
    section = _schema_section("/openfoam/<case>")
    with h5py.File(out, "r") as f:
        (g,) = f["openfoam"].values()
        names = set(g.attrs) | set(g)
    assert len(names) > 25
    for name in names:
        assert f"`{name}`" in section or f"{name}`" in section or f"`{name}," in section, name
    section = _schema_section("/uncertainty")
    for name in (*OUTPUTS, *SOBOL_OUTPUTS, "S1", "ST_conf", "probability", "bases"):
        assert f"`{name}`" in section or f"{name}," in section or f"{name}}}" in section, name
    section = _schema_section("/design/<case>")
    for name in (*(c for c, _ in COSTS), "pairs", "peak_omega", "pareto", "admissible",
                 "recommended", "limits"):
        assert f"`{name}`" in section, name
