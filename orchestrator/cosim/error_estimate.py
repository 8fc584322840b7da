"""Coupling-error estimate of a run: the same case again at dt/2, Richardson extrapolation.

The co-simulation error at a coupling step dt behaves as ``x(dt) - x* ~ C dt^p`` with p = 1
for explicit coupling (the one-step lag of the held moments) and p = 2 for converged implicit
coupling (trapezoidal load), before and after latch impacts. With the run repeated at dt/2::

    x(dt) - x*  ~  (x(dt) - x(dt/2)) * 2^p / (2^p - 1)

(2 (x(dt) - x(dt/2)) explicit, 4/3 (x(dt) - x(dt/2)) implicit). The estimate is signed: the
error of the run at dt, positive when its value is above the converged one. It is estimated for
the deployment time and, at every latch or stop contact, for the contact time, the angles of
both axes at the contact (the contacting axis sits exactly on its stop, so its own entry is 0;
in the sequential modes the other axis is locked too). Measured against a reference at dt = 1/16 ms
(``tests/test_order_latches.py``, dt = 2 and 1 ms, both schemes): estimate / true error 0.96-1.32
on synchronous 40 m/s, fixed-first 10 m/s and nonfixed-first 20 m/s. It is only as good as the
asymptotic range: for explicit coupling on nonfixed-first 40 m/s, whose error ratio per halving
after the first latch is 1.3-4.4, the deploy-time estimate is 1.5 times the true error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from .backends import Backend
from .integrator import ChainIntegrator
from .loop import CouplingSettings, RunResult, TimeSettings, run

#: order in dt of the coupling error of each scheme
ORDER = {"explicit": 1, "implicit": 2}


@dataclass(frozen=True)
class CouplingErrorEstimate:
    """Estimated coupling error of one run at coupling step ``dt`` [s] (``order`` in dt).

    ``deploy_time`` [s] (nan when either run did not deploy); per latch or stop contact, in
    order: ``contact_times`` [s] and ``contact_theta`` ((theta1, theta2) at the contact [rad]);
    ``contact_kinds`` ('axis1 latch', ...). Empty when the two runs' contact sequences differ
    (``note`` says so). All are errors of the run at dt: value(dt) - converged value.
    """

    dt: float
    order: int
    deploy_time: float
    contact_times: tuple[float, ...] = ()
    contact_theta: tuple[tuple[float, float], ...] = ()
    contact_kinds: tuple[str, ...] = ()
    note: str = ""

    @property
    def theta_at_contacts(self) -> float:
        """Largest |estimated angle error| at any contact [rad] (nan without contacts)."""
        vals = [abs(v) for pair in self.contact_theta for v in pair]
        return max(vals) if vals else math.nan

    def text(self) -> str:
        """One sentence for a run summary (ms and deg)."""
        out = (f"Coupling-error estimate at dt = {self.dt * 1e3:g} ms (order {self.order}, "
               f"Richardson from dt/2): deploy time {_ms(self.deploy_time)}")
        if self.contact_times:
            out += ", contact times " + ", ".join(
                f"{k} {_ms(e)}" for k, e in zip(self.contact_kinds, self.contact_times))
            if self.theta_at_contacts > 0.0:
                out += (", angles at the contacts up to "
                        f"{math.degrees(self.theta_at_contacts):.3g} deg")
        return out + (f" ({self.note})." if self.note else ".")


def _ms(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x * 1e3:+.3g} ms"


def _contacts(result: RunResult) -> list:
    return [e for e in result.events if e.kind != "release"]


def richardson(coarse: RunResult, fine: RunResult, dt: float, scheme: str
               ) -> CouplingErrorEstimate:
    """The estimate of ``coarse`` (run at ``dt`` [s]) from ``fine`` (the same case at dt/2)."""
    p = ORDER[scheme]
    factor = 2.0 ** p / (2.0 ** p - 1.0)
    deploy = factor * (coarse.deploy_time - fine.deploy_time)
    c, f = _contacts(coarse), _contacts(fine)
    if [(e.axis, e.kind) for e in c] != [(e.axis, e.kind) for e in f]:
        return CouplingErrorEstimate(dt, p, deploy, note="contact sequences differ at dt and "
                                     "dt/2: no per-contact estimate")
    return CouplingErrorEstimate(
        dt, p, deploy,
        contact_times=tuple(factor * (a.time - b.time) for a, b in zip(c, f)),
        contact_theta=tuple((factor * (a.theta[0] - b.theta[0]),
                             factor * (a.theta[1] - b.theta[1])) for a, b in zip(c, f)),
        contact_kinds=tuple(f"axis{a.axis + 1} {a.kind}" for a in c))


def estimate_coupling_error(integrator: Callable[[], ChainIntegrator], backend: Backend,
                            time: TimeSettings, coupling: CouplingSettings,
                            result: RunResult) -> CouplingErrorEstimate:
    """Run the case again at dt/2 (a fresh ``integrator()``, the same stateless ``backend``)
    and estimate the coupling error of ``result`` (the run at ``time.dt``)."""
    fine = run(integrator(), backend, replace(time, dt=0.5 * time.dt), coupling)
    return richardson(result, fine, time.dt, coupling.scheme)
