"""The Python blocks of docs/api.md run, in order, in the repository root."""

from __future__ import annotations

import re
from pathlib import Path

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


def test_readme_links_resolve():
    text = (REPO / "README.md").read_text()
    targets = re.findall(r"\]\(([^)#]+)\)", text)
    assert targets
    missing = [t for t in targets if not t.startswith("http") and not (REPO / t).exists()]
    assert not missing, missing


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
