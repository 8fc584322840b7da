"""Hinge moments for the lanes of a batch, one call per coupling step.

:func:`lane_backend` turns the lanes' scalar backends (one per lane, as built for single runs)
into one evaluator::

    moments(lanes, t, Y, acc) -> (Q (2, n) [N*m], errors {column: reason})

``lanes`` (n,) are indices into the backends the evaluator was built from, ``Y`` (>= 4, n) the
lanes' states (rows theta1, theta2 [rad], omega1, omega2 [rad/s]), ``acc`` (2, n) [rad/s^2] the
accelerations (only for evaluators with ``needs_acceleration``; the built-in backends are
quasi-steady). Signs and frames are those of :mod:`orchestrator.cosim.backends`. A column listed
in ``errors`` is a lane whose evaluation raised (the reason is the exception's text); its moments
are nan and the other columns are unaffected.

* ``vacuum``: zeros; ``analytic``: the spring-damper formula on arrays (per-lane constants);
* ``panel``: :class:`~orchestrator.cosim.panel_batch.BatchHingeMoments` (the panel model's
  compiled batch kernel), lanes grouped by wing model, chain and air (density, viscosity),
  airspeed per lane;
* a backend class of its own (a plugin such as ``surrogate``) with a ``lane_evaluator(backends)``
  class method: what that returns (an object with ``name``, ``needs_acceleration`` and
  ``moments``);
* anything else, or a mix of kinds: each lane's own ``hinge_moments`` (the scalar calls).

Each lane's moments depend on that lane alone: the kernels are elementwise, and the panel's
compiled kernel sums every state on its own in a fixed order (no BLAS product, whose rounding
depends on the shape of the whole batch), so a lane's numbers do not depend on which other
lanes share the call, nor on how many.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .backends import AnalyticBackend, Backend, VacuumBackend, spring_damper
from .panel_backend import PanelBackend
from .panel_batch import BatchHingeMoments, stacked_arguments
from .panel_kernel import chain_constants, grouped_hinge_moments


def lane_backend(backends: Sequence[Backend]):
    """The batch evaluator of ``backends`` (one per lane; see the module docstring)."""
    kinds = {type(b) for b in backends}
    if len(kinds) == 1:
        kind = kinds.pop()
        if kind in _BUILT_IN:
            return _BUILT_IN[kind](backends)
        if hasattr(kind, "lane_evaluator"):
            return kind.lane_evaluator(backends)
    return _PerLane(backends)


class _Vacuum:
    name = "vacuum"
    needs_acceleration = False

    def __init__(self, backends):
        pass

    def moments(self, lanes, t, Y, acc):
        return np.zeros((2, len(lanes))), {}


class _Analytic:
    name = "analytic"
    needs_acceleration = False

    def __init__(self, backends):
        self.k = np.array([b.stiffness for b in backends], dtype=float).T
        self.c = np.array([b.damping for b in backends], dtype=float).T
        self.n = np.array([b.neutral for b in backends], dtype=float).T

    def moments(self, lanes, t, Y, acc):
        return spring_damper(self.k[:, lanes], self.c[:, lanes], self.n[:, lanes], Y[:2],
                             Y[2:4]), {}


def _isolated(evaluate: Callable, n: int) -> tuple[np.ndarray, dict[int, str]]:
    """``evaluate(cols) -> (len(cols), 2)`` for all n columns; if the batch raises, column by
    column, so that only the columns that raise fail."""
    try:
        # C order, as every other evaluator returns it: an F-ordered (2, n) would make
        # numba compile the lane kernels a second time
        return np.ascontiguousarray(evaluate(np.arange(n)).T), {}
    except Exception:  # find the lanes that raise
        Q, errors = np.full((2, n), math.nan), {}
        for c in range(n):
            try:
                Q[:, c] = evaluate(np.array([c]))[0]
            except Exception as exc:
                errors[c] = str(exc)
        return Q, errors


class _Panel:
    """Panel lanes in one compiled call per step (``panel_kernel.grouped_hinge_moments``):
    lanes that share a wing model (its planform and lattice), chain constants and air
    (density, viscosity) share a wing index; the airspeed is per lane."""

    name = "panel"
    needs_acceleration = False

    def __init__(self, backends):
        keys: dict[tuple, int] = {}
        of_backend: dict[int, int] = {}   # lanes of one case's torques share its backend
        firsts: list[PanelBackend] = []
        wing = []
        for b in backends:
            if id(b) not in of_backend:
                key = (id(b.model), chain_constants(b.chain).tobytes(), b.rho, b.mu)
                if key not in keys:
                    keys[key] = len(firsts)
                    firsts.append(b)
                of_backend[id(b)] = keys[key]
            wing.append(of_backend[id(b)])
        self.wing = np.array(wing, dtype=np.int64)
        self.airspeed = np.array([-b.v_air_b[0] for b in backends])
        self.kernels = [BatchHingeMoments(b) for b in firsts]
        self._arguments = stacked_arguments(self.kernels)

    def moments(self, lanes, t, Y, acc):
        q, qd = Y[:2].T, Y[2:4].T
        V, wing = self.airspeed[lanes], self.wing[lanes]

        def evaluate(c):
            out = np.empty((len(c), 2))
            grouped_hinge_moments(q[c], qd[c], V[c], wing[c], *self._arguments, out)
            return out

        return _isolated(evaluate, len(lanes))


class _PerLane:
    """Each lane's own scalar backend (custom backends, mixed kinds)."""

    needs_acceleration = True

    def __init__(self, backends):
        self.backends = list(backends)
        names = {b.name for b in self.backends}
        self.name = names.pop() if len(names) == 1 else "mixed"

    def moments(self, lanes, t, Y, acc):
        Q, errors = np.full((2, len(lanes)), math.nan), {}
        for c, k in enumerate(lanes):
            y = Y[:4, c].tolist()
            a = (0.0, 0.0) if acc is None else (float(acc[0, c]), float(acc[1, c]))
            try:
                r = self.backends[k].hinge_moments(t, (y[0], y[1]), (y[2], y[3]), a)
                Q[:, c] = float(r[0]), float(r[1])
            except Exception as exc:
                errors[c] = str(exc)
        return Q, errors


#: the batch evaluators of the built-in backends (plugins bring their own ``lane_evaluator``)
_BUILT_IN = {VacuumBackend: _Vacuum, AnalyticBackend: _Analytic, PanelBackend: _Panel}


def bytes_per_lane(backend: Backend) -> int:
    """Working memory [bytes] of one lane's hinge-moment evaluation in a batch: the panel
    kernel holds ~390 B per strip and state (measured with tracemalloc: 15.6 kB at 40 strips);
    the others a few arrays of a few columns."""
    model = getattr(backend, "model", None)
    if model is not None and hasattr(model, "n_span"):
        return 400 * int(model.n_span) + 2000
    return 2000
