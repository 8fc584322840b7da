"""Packages: everything under orchestrator/, surrogate/ and udf_templates/, plus the paper's
cases (``cases/paper/*.yaml``) shipped as the package ``orchestrator.paper_cases`` so that an
installed wheel can run ``foldwing reproduce``. The metadata lives in pyproject.toml."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["orchestrator*", "surrogate*", "udf_templates*"])
    + ["orchestrator.paper_cases"],
    package_dir={"orchestrator.paper_cases": "cases/paper"},
)
