"""Fixtures of the surrogate tests: a small grid (mechanics) and the real default grid
(accuracy), both built once per session from the paper study (one wing, five airspeeds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.io.spec import CaseSpec, load_case, load_cases

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "cases" / "paper"
PAPER_CASES = sorted(p.stem for p in PAPER.glob("*_[0-9]*.yaml"))
SMALL_GRID = (9, 9, 13, 13)


def paper(name: str) -> CaseSpec:
    return load_case(PAPER / f"{name}.yaml")


def with_backend(spec: CaseSpec, backend: dict, **over) -> CaseSpec:
    data = spec.model_dump(mode="json")
    data["backend"] = backend
    data.update(over)
    return CaseSpec.model_validate(data)


@pytest.fixture(scope="session")
def study():
    return load_cases(PAPER / "study.yaml")


@pytest.fixture(scope="session")
def small_surrogate(study, tmp_path_factory):
    """(Surrogate, path) on a 9 x 9 x 13 x 13 grid: for mechanics, not accuracy."""
    from surrogate.build import build

    s = build(study, counts=SMALL_GRID, n_validation=400)
    path = tmp_path_factory.mktemp("small") / "small.h5"
    s.save(path)
    return s, path


@pytest.fixture(scope="session")
def paper_surrogate(study, tmp_path_factory):
    """(Surrogate, path) on the default grid (what `foldwing surrogate build` writes)."""
    from surrogate.build import build

    s = build(study, workers=2)
    path = tmp_path_factory.mktemp("paper") / "paper.h5"
    s.save(path)
    return s, path
