"""A backend kind in one module: a torsion spring on each hinge, with batched lanes.

The test plugin of ``tests/test_backend_plugin.py``: its registry entry is the entry point in
``torsion_test-0.1.dist-info/entry_points.txt`` (what a package's pyproject.toml declares)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from orchestrator.cosim.backends import HingeLoads
from orchestrator.io.spec_base import _Strict


class TorsionSpec(_Strict):
    """``backend: {kind: torsion-test, stiffness: K}``: Q_i = -K theta_i [N*m]."""

    DESCRIPTION: ClassVar[str] = "a torsion spring on each hinge (test plugin)"

    kind: Literal["torsion-test"]
    stiffness: float = 2.0


class TorsionBackend:
    """One state per call."""

    name = "torsion-test"

    def __init__(self, stiffness: float):
        self.k = float(stiffness)

    def hinge_moments(self, t, q, qd, qdd) -> HingeLoads:
        return HingeLoads(-self.k * q[0], -self.k * q[1], None)

    @classmethod
    def lane_evaluator(cls, backends) -> TorsionLanes:
        return TorsionLanes(backends)


class TorsionLanes:
    """Every lane of a batch in one call per coupling step."""

    name = "torsion-test"
    needs_acceleration = False
    calls = 0

    def __init__(self, backends):
        self.k = np.array([b.k for b in backends])

    def moments(self, lanes, t, Y, acc):
        TorsionLanes.calls += 1
        return -self.k[lanes] * np.asarray(Y[:2]), {}


def backend():
    """The entry point: (spec model, factory)."""
    return TorsionSpec, lambda spec, chain: TorsionBackend(spec.backend.stiffness)
