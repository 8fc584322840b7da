"""The co-simulation loop: the backend and the chain dynamics advance together every dt.

Coupling schemes (reference/cosim.md, preCICE terminology):

* ``explicit`` (serial-explicit, what a Fluent motion UDF does): the hinge moments are evaluated
  once at the start of step n from the state at t_n and held over the step. One-step lag: the
  coupling error is first order in dt. A step with a latch or stop contact inside (located
  exactly, the impact applied there) is re-driven after the fact from its last contact on, as
  if the moments had been queried there (:func:`redrive_impulse`: impulses on the rates at its
  end and at the next step's end): the moments held from t_n belong to the pre-impact motion,
  and holding them over the share of the step after the impact (a share that varies
  irregularly with dt) made the error after a latch stop shrinking regularly. Still one
  backend query per step, and first order after latch impacts as before them
  (``tests/test_order_latches.py``).
* ``implicit`` (serial-implicit with fixed-point iterations): the moments over step n vary
  linearly from Q(t_n) to the end value Q_{n+1} (a step with a latch or stop contact inside is
  split into windows that end exactly at the contact, located with the window's own waveform,
  and restart from a fresh backend query after the impact), and Q_{n+1} is iterated until
  ``|Q~ - Q^k| <= atol + rtol |Q~|`` where ``Q~`` is the backend's answer at the end state;
  the dynamics state is checkpointed and restored between iterations. Under-relaxation is
  constant (``Q^{k+1} = Q^k + w r``) or Aitken's dynamic factor. Converged, the load is
  integrated by the trapezoidal rule in time, so the coupled scheme is second order in dt,
  after latch impacts as before them (``tests/test_order_latches.py``).

The dynamics may sub-step inside a coupling step (``substeps``); the coupling step stays dt.

The backend is driven only through its lifecycle (:mod:`orchestrator.cosim.lifecycle`):
``initialize`` before the first load, ``advance`` for every load, ``write_checkpoint`` at the
start of every implicit window and ``read_checkpoint`` before every re-iteration, ``finalize``
on every exit path. A pure-function backend is wrapped by ``StatelessBackend``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import interrupts
from .backends import Backend
from .chain_laws import DIVERGED
from .history import (  # noqa: F401  (CHANNELS, ROW_WIDTH, history_row: re-exported)
    CHANNELS,
    ROW_WIDTH,
    history_arrays,
    history_row,
)
from .integrator import ChainIntegrator, ChainState, ChatterError, Event
from .lifecycle import BackendSetup, CoupledBackend, LoadState, coupled, session
from .outcome import Outcome, Verdict


class BackendError(RuntimeError):
    """The backend raised or returned a non-finite moment."""


@dataclass(frozen=True)
class TimeSettings:
    """dt [s] coupling step, t_max [s] deployment time limit, t_end [s] end of the run,
    substeps: dynamics steps per coupling step."""

    dt: float = 0.002
    t_max: float = 1.0
    t_end: float = 1.0
    substeps: int = 1

    @property
    def n_steps(self) -> int:
        """The coupling steps of a run to ``t_end``."""
        return step_count(self.t_end, self.dt)


def step_count(t_end: float, dt: float) -> int:
    """Steps of ``dt`` [s] from 0 to ``t_end`` [s]: the nearest whole number (a t_end that is
    not a multiple of dt ends on the step nearest to it)."""
    return int(round(t_end / dt))


SCHEMES = ("explicit", "implicit")
RELAXATIONS = ("aitken", "constant")


@dataclass(frozen=True)
class CouplingSettings:
    """How the dynamics and the aero backend exchange loads at each coupling step.

    ``scheme``: ``explicit`` (one backend query per step with the loads held from its start:
    the Fluent UDF's one-step lag, first order in dt) or ``implicit`` (fixed-point iterations
    on the step's loads until they change by less than ``rtol`` relative and ``atol`` [N*m],
    at most ``max_iterations``; second order). ``relaxation`` of the iterations: ``aitken``
    (dynamic, starting at ``omega``) or ``constant`` (``omega`` throughout)."""

    scheme: str = "explicit"
    relaxation: str = "aitken"
    omega: float = 0.5
    rtol: float = 1e-8
    atol: float = 1e-10
    max_iterations: int = 50

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"coupling scheme must be one of {', '.join(SCHEMES)}, got "
                             f"{self.scheme!r}")
        if self.relaxation not in RELAXATIONS:
            raise ValueError(f"coupling relaxation must be one of {', '.join(RELAXATIONS)}, "
                             f"got {self.relaxation!r}")

    @property
    def implicit(self) -> bool:
        return self.scheme == "implicit"


@dataclass
class RunResult:
    """History and outcome of one co-simulated deployment.

    ``arrays['t']`` [s] and the :data:`~orchestrator.cosim.history.CHANNELS` arrays (names,
    shapes, units and meaning in :data:`~orchestrator.cosim.history.CHANNEL_LIST`), one row per
    coupling step boundary
    (row n: the state at t_n and the hinge moments used from t_n on). The drive, aero and joint
    work integrals are integrated with the motion (exact to the integrator); ``work_gravity``
    per axis is the trapezoidal integral of -G_i omega_i over the steps (their sum matches
    -delta V to O(dt^2); the energy balance uses V itself). ``arrival`` [s]: time
    each axis reached its deployed angle (nan if not). ``outcome``: an
    :class:`~orchestrator.cosim.outcome.Outcome`, the text 'deployed', 'not deployed by t_end'
    or 'failed: reason' (with '; coupling not converged in N steps' appended when implicit
    iterations hit their cap) carrying its ``verdict`` and ``reason``; a text given is parsed.
    """

    arrays: dict[str, np.ndarray]
    events: list[Event]
    outcome: Outcome
    arrival: tuple[float, float]
    nonconverged_steps: int = 0
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.outcome = Outcome.parse(self.outcome)

    @property
    def deploy_time(self) -> float:
        """Time [s] at which the last axis arrived at its deployed angle (nan if not)."""
        return max(self.arrival) if not any(math.isnan(a) for a in self.arrival) else math.nan

    @property
    def deployed(self) -> bool:
        return self.outcome.deployed

    def to_xarray(self):
        """The histories as an ``xarray.Dataset`` (coordinates ``t`` [s], ``axis`` 1/2; see
        :func:`orchestrator.cosim.frames.to_xarray`); needs the extra ``[xarray]``."""
        from .frames import to_xarray

        return to_xarray(self)

    def to_dataframe(self):
        """The histories as a ``pandas.DataFrame`` indexed by ``t`` [s], columns ``theta_1``,
        ``theta_2``, ... in channel order (see :func:`orchestrator.cosim.frames.to_dataframe`);
        needs the extra ``[dataframe]``."""
        from .frames import to_dataframe

        return to_dataframe(self)


class _Recorder:
    """Rows of plain floats while running (cheap), arrays at the end."""

    def __init__(self):
        self.rows: list[tuple] = []

    def add(self, t, st: ChainState, integ: ChainIntegrator, Q, iters, resid) -> None:
        y = st.y
        self.rows.append(history_row(
            t, y, (int(st.status[0]), int(st.status[1])), Q,
            integ.loads(y, st.status, Q[0], Q[1]),
            integ.dynamics.energy_and_gravity(y[0], y[1], y[2], y[3]), iters, resid))

    def arrays(self) -> dict[str, np.ndarray]:
        return history_arrays(self.rows)


def raised_message(name: str, n: int, t: float, y, exc) -> str:
    """Why a run failed: backend ``name`` raised ``exc`` at step n from state y."""
    return (f"backend '{name}' raised at step {n} (t={t:.6g} s, "
            f"theta={y[0]:.6g},{y[1]:.6g} rad, omega={y[2]:.6g},{y[3]:.6g} rad/s): {exc}")


#: largest plausible hinge moment [N*m]: far above any wing the specs admit, far below where
#: the chain's energy arithmetic would overflow
MAX_HINGE_MOMENT = 1e9


def plausible(q1: float, q2: float) -> bool:
    """Both hinge moments finite and within :data:`MAX_HINGE_MOMENT`."""
    return abs(q1) <= MAX_HINGE_MOMENT and abs(q2) <= MAX_HINGE_MOMENT   # False for nan


def nonfinite_message(name: str, n: int, t: float, y, q1: float, q2: float) -> str:
    """Why a run failed: backend ``name`` returned a non-finite or implausible moment at step
    n."""
    what = "non-finite" if not (math.isfinite(q1) and math.isfinite(q2)) else \
        f"implausible (beyond {MAX_HINGE_MOMENT:g} N*m)"
    return (f"backend '{name}' returned {what} hinge moments ({q1}, {q2}) at step {n} "
            f"(t={t:.6g} s, theta={y[0]:.6g},{y[1]:.6g} rad, omega={y[2]:.6g},{y[3]:.6g} rad/s)")


def diverged(y) -> bool:
    """An angle or rate not below :data:`~orchestrator.cosim.chain_laws.DIVERGED` (rad, rad/s),
    or not finite: the run has diverged."""
    return not all(abs(v) < DIVERGED for v in y[:4])


def diverged_message(n: int, t: float, y) -> str:
    return f"state diverged at step {n} (t={t:.6g} s): {tuple(y[:4])}"


class _Link:
    """The loop's end of the backend lifecycle: the backend's time (the end of its last
    ``advance``), its checkpoint, and one-line reasons for every failure (any exception of the
    backend becomes a :class:`BackendError`, so the run fails with its history kept)."""

    def __init__(self, backend: CoupledBackend):
        self.backend = backend
        self.name = backend.name
        self._advance = backend.advance
        self.t = 0.0              # [s] where the backend's flow is
        self._t_saved = 0.0
        self._moved = False       # advanced since the last checkpoint written or read
        self.finalize_error: str | None = None

    def initialize(self, setup: BackendSetup) -> None:
        try:
            self.backend.initialize(setup)
        except Exception as exc:
            raise BackendError(f"backend '{self.name}' failed to initialize: {exc}") from exc

    def finalize(self) -> None:
        try:
            self.backend.finalize()
        except Exception as exc:  # reported in the outcome, never masks the run's own error
            self.finalize_error = f"backend '{self.name}' failed to finalize: {exc}"

    def query(self, n: int, t: float, y, acc) -> tuple[float, float]:
        """The hinge moments at t [s] for the chain state y after step n."""
        try:
            loads = self._advance(t, t - self.t, LoadState((y[0], y[1]), (y[2], y[3]), acc))
            q1, q2 = float(loads[0]), float(loads[1])
        except Exception as exc:  # any backend failure ends the run, history kept
            raise BackendError(raised_message(self.name, n, t, y, exc)) from exc
        self.t, self._moved = t, True
        if not plausible(q1, q2):
            raise BackendError(nonfinite_message(self.name, n, t, y, q1, q2))
        return q1, q2

    def checkpoint(self) -> None:
        self._call(self.backend.write_checkpoint, "write_checkpoint")
        self._t_saved, self._moved = self.t, False

    def restore(self) -> None:
        if self._moved:
            self._call(self.backend.read_checkpoint, "read_checkpoint")
            self.t, self._moved = self._t_saved, False

    def _call(self, method, what: str) -> None:
        try:
            method()
        except Exception as exc:
            raise BackendError(f"backend '{self.name}' raised in {what} at t={self.t:.6g} s: "
                               f"{exc}") from exc


def run(integrator: ChainIntegrator, backend: Backend | CoupledBackend, time: TimeSettings,
        coupling: CouplingSettings = CouplingSettings(),
        progress: Callable[[float], None] | None = None,
        initial: ChainState | None = None) -> RunResult:
    """Co-simulate one deployment from the stowed pose (or ``initial``) until both axes have
    arrived at their deployed angles or t_end.

    ``backend``: a lifecycle backend (:class:`~orchestrator.cosim.lifecycle.CoupledBackend`)
    or a pure function of the state (wrapped by ``StatelessBackend``); it is initialized here
    and finalized on every exit path. A backend failure (an exception, a non-finite moment)
    ends the run as ``failed: reason`` with the history up to that step. An interrupt
    (KeyboardInterrupt, and so SIGTERM in the CLI) is raised on, carrying that history as
    ``exc.run_result`` (outcome ``failed: interrupted after t=... s``, ``meta['interrupted']``
    True), also when a second one lands while it is gathered. ``meta['backend']``: the
    backend's name."""
    dt, m = time.dt, time.substeps
    n_steps = time.n_steps
    st = initial if initial is not None else integrator.initial_state()
    rec = _Recorder()
    implicit = coupling.implicit
    failure, nonconv = None, 0
    name = backend.name
    link = _Link(coupled(backend))
    setup = BackendSetup(dt=dt, t_end=time.t_end, scheme=coupling.scheme,
                         q0=(float(st.y[0]), float(st.y[1])))
    try:
        with session(link, setup):
            Q = link.query(0, 0.0, st.y, (0.0, 0.0))  # at rest: no acceleration known yet
            integrator.check_stops(st, 0.0, (0.0, dt, Q[0], Q[1], 0.0, 0.0))
            rec.add(0.0, st, integrator, Q, 1, 0.0)
            redrive = None   # explicit: the second stage of a contact's re-drive, pending
            for n in range(n_steps):
                t = n * dt
                if implicit:
                    Q_end, iters, resid, ok = _implicit_window(integrator, link, st, n, t, dt,
                                                               m, Q, coupling)
                    nonconv += not ok
                else:
                    n_events = len(st.events)
                    _advance(integrator, st, t, dt, m, Q, Q)
                    Q_end, iters, resid = None, 1, 0.0
                t1 = (n + 1) * dt
                if Q_end is None:
                    acc_end = integrator.loads(st.y, st.status, Q[0], Q[1])[:2]
                    Q_end = link.query(n + 1, t1, st.y, acc_end)
                    J, redrive = redrive_impulse(t1, last_contact(st.events, n_events), Q,
                                                 Q_end, redrive, dt)
                    integrator.apply_impulse(st, *J)
                rec.add(t1, st, integrator, Q_end, iters, resid)
                Q = Q_end
                if diverged(st.y):
                    raise BackendError(diverged_message(n + 1, t1, st.y))
                if progress is not None:
                    progress(t1)
                if not any(math.isnan(a) for a in st.arrival):
                    break
    except (BackendError, ChatterError) as exc:
        failure = str(exc)
    except KeyboardInterrupt as exc:   # Ctrl-C, SIGTERM: the rows so far go with it
        interrupts.holding = True   # a further one is noted from here on (in the CLI)
        interrupt = exc
        try:
            kept = _interrupted(rec, st, nonconv, name)
        except KeyboardInterrupt as again:   # a second Ctrl-C while the rows are gathered
            interrupt, kept = again, _interrupted(rec, st, nonconv, name)
        interrupt.run_result = kept
        raise interrupt from None
    if failure is None and link.finalize_error is not None:
        failure = str(link.finalize_error)
    verdict = Verdict.FAILED if failure is not None else Verdict.NOT_DEPLOYED \
        if any(math.isnan(a) for a in st.arrival) else Verdict.DEPLOYED
    outcome = Outcome(verdict, failure or "", nonconv)
    return RunResult(arrays=rec.arrays(), events=list(st.events), outcome=outcome,
                     arrival=(st.arrival[0], st.arrival[1]), nonconverged_steps=nonconv,
                     meta={"backend": name})


def _interrupted(rec: _Recorder, st: ChainState, nonconv: int, backend: str) -> RunResult:
    """What an interrupted run keeps: its rows so far, outcome ``failed: interrupted``."""
    arrays = rec.arrays()
    t_last = float(arrays["t"][-1]) if len(arrays["t"]) else 0.0
    return RunResult(arrays=arrays, events=list(st.events),
                     outcome=Outcome(Verdict.FAILED, f"interrupted after t={t_last:.6g} s"),
                     arrival=(st.arrival[0], st.arrival[1]), nonconverged_steps=nonconv,
                     meta={"interrupted": True, "backend": backend})


def redrive_impulse(t1: float, t_c: float | None, q_held, q_end, pending, dt: float):
    """Explicit coupling's re-drive of a step with a latch or stop contact inside.

    The moments held over step [t_n, t1] were queried at t_n, before the impact; the impact
    changes them by O(1) (they depend on the rates, and the latching rate drops to zero), so
    holding them past the last contact t_c leaves an impulse error ``(Q(t_c+) - Q_held) tau``,
    ``tau = t1 - t_c``, whose share ``tau / dt`` of the step varies irregularly with dt: the
    error after a latch stopped shrinking regularly. The scheme should instead restart at t_c
    holding Q(t_c+) over tau, as if queried there. Without a query at t_c (a Fluent run has
    none) the rest of the step is re-driven after the fact, as impulses on the rates:

    1. at t1 (a contact in the step): ``J = tau (Q_end - Q_held)``, Q_end = Q(t1) being the
       first post-contact moments, Q(t_c+) to O(tau);
    2. at the next step's end t2 = t1 + dt (no contact in that step): the O(tau) part taken
       back with the post-contact slope, Q(t_c+) ~ Q(t1) - tau (Q(t2) - Q(t1)) / dt:
       ``J = -tau^2 (Q(t2) - Q(t1)) / dt``. (Without it an axis released from rest at the
       contact, its moments ramping from there, kept an O(tau dt) error whose share also
       varied with dt.)

    Parameters
    ----------
    t1 : float
        End of the step [s].
    t_c : float or None
        Time of the step's last contact [s] (None: no contact in it).
    q_held, q_end : pair of float
        The moments held over the step and those queried at t1 [N*m] (axis 1, 2; positive
        about each joint's axis, right-hand rule, as everywhere).
    pending : tuple or None
        Stage 2 left by the previous step: (tau [s], Q(t1) of that step [N*m]).
    dt : float
        Coupling step [s].

    Returns
    -------
    J : pair of float
        The generalized impulse [N*m*s] (same signs as the moments) to apply at t1
        (:meth:`~orchestrator.cosim.integrator.ChainIntegrator.apply_impulse`).
    pending : tuple or None
        Stage 2 for the next step's end.
    """
    if t_c is not None:   # stage 1 (a pending stage 2 is dropped: the new jump is in Q_end)
        tau = t1 - t_c
        return ((tau * (q_end[0] - q_held[0]), tau * (q_end[1] - q_held[1])),
                (tau, (q_end[0], q_end[1])) if tau > 0.0 else None)
    if pending is not None:
        tau, q1 = pending
        f = tau * tau / dt
        return (-f * (q_end[0] - q1[0]), -f * (q_end[1] - q1[1])), None
    return (0.0, 0.0), None


def last_contact(events, start: int) -> float | None:
    """Time [s] of the last latch or stop contact in ``events[start:]`` (None: none)."""
    for e in reversed(events[start:]):
        if e.kind != "release":
            return e.time
    return None


def _advance(integ: ChainIntegrator, st: ChainState, t: float, dt: float, m: int,
             Q0, Q1) -> None:
    load = (t, dt, Q0[0], Q0[1], Q1[0] - Q0[0], Q1[1] - Q0[1])
    h = dt / m
    for k in range(m):
        integ.advance(st, t + k * h, h, load)


def _checkpoint(st: ChainState, link: _Link):
    """Save the dynamics state and have the backend write its checkpoint (same instant)."""
    link.checkpoint()
    return st.y, list(st.status), len(st.events), list(st.arrival)


def _restore(st: ChainState, saved, link: _Link) -> None:
    """Back to ``saved``; the backend reads its checkpoint if it has advanced since."""
    link.restore()
    st.y, st.status, st.arrival = saved[0], list(saved[1]), list(saved[3])
    del st.events[saved[2]:]


def _implicit_window(integ, link: _Link, st: ChainState, n, t, dt, m, Q0,
                     cs: CouplingSettings):
    """One implicit coupling step [t, t + dt], split at every latch or stop contact inside it.

    A contact makes the hinge moments jump (they depend on the rates: the latching rate drops
    to zero), so a linear waveform across it would carry an O(dt) impulse error. A step whose
    converged full-step attempt has a contact is redone as windows: the first ends exactly at
    the contact located with its own waveform (:func:`_implicit_to_contact`), the impact is
    applied, the backend is queried afresh at the post-impact state, and the iterations restart
    for the rest of the step (which may hold the next contact). Returns (Q_end, iterations,
    residual, converged); iterations count every backend query of the step.
    """
    t_stop, iters, ok = t + dt, 0, True
    while True:
        saved = _checkpoint(st, link)
        Q_end, k, resid, conv = _implicit_step(integ, link, st, saved, n, t, t_stop - t, m, Q0,
                                               cs)
        iters += k
        if not _contacts_inside(st, saved, t, t_stop, dt):
            return Q_end, iters, resid, ok and conv
        t_guess = next(e.time for e in st.events[saved[2]:] if e.kind != "release")
        _restore(st, saved, link)
        contact, Q_e, k, conv = _implicit_to_contact(integ, link, st, saved, n, t, t_stop, m,
                                                     Q0, cs, t_guess)
        iters += k
        if contact is None or contact.time <= t + 1e-9 * dt:
            # with the window's own waveform the contact is not reached inside the step (or
            # only at its start): one window over the rest of the step, as without a contact
            _restore(st, saved, link)
            Q_end, k, resid, conv = _implicit_step(integ, link, st, saved, n, t, t_stop - t, m,
                                                   Q0, cs)
            return Q_end, iters + k, resid, ok and conv
        ok = ok and conv
        integ.impact(st, contact, (contact.time, 1.0, Q_e[0], Q_e[1], 0.0, 0.0))
        t = contact.time
        # the post-impact accelerations under the pre-impact moments (a backend's only hint)
        acc = integ.loads(st.y, st.status, Q_e[0], Q_e[1])[:2]
        Q0 = link.query(n + 1, t, st.y, acc)
        iters += 1


def _contacts_inside(st: ChainState, saved, t: float, t_stop: float, dt: float) -> bool:
    """A latch or stop contact logged since ``saved`` strictly inside (t, t_stop)."""
    eps = 1e-9 * dt
    return any(e.kind != "release" and t + eps < e.time < t_stop - eps
               for e in st.events[saved[2]:])


def _implicit_to_contact(integ, link: _Link, st: ChainState, saved, n, t, t_stop, m, Q0,
                         cs: CouplingSettings, t_guess: float):
    """The window from ``t`` to the first contact before ``t_stop``, its end located with its
    own waveform: the moments ramp linearly from Q0 at t to Q^k at t + tau^k (the ramp
    continued past it), the dynamics stop at the first contact t_c, the backend answers at the
    pre-impact state there, and tau^{k+1} = t_c - t (tau^0 = t_guess - t, the full-step
    attempt's contact). Iterated on Q^k until the moment residual and the change of tau (below
    1e-10 of the window) both converge. ``saved``: the checkpoint at t.

    Returns (contact or None, Q at the pre-impact state, iterations, converged); ``st`` is left
    at the pre-impact state."""
    h = (t_stop - t) / m
    tau = [t_guess - t]
    found: list = [None]

    def window(Qk):
        _restore(st, saved, link)
        load = (t, tau[0], Q0[0], Q0[1], Qk[0] - Q0[0], Qk[1] - Q0[1])
        contact = None
        for k in range(m):
            contact = integ.advance(st, t + k * h, h, load, until_contact=True)
            if contact is not None:
                break
        found[0] = contact
        if contact is None:
            return None, False
        settled = abs(contact.time - t - tau[0]) <= 1e-10 * (t_stop - t)
        tau[0] = contact.time - t
        acc = integ.loads(st.y, st.status, Qk[0], Qk[1])[:2]
        return link.query(n + 1, contact.time, st.y, acc), settled

    Q_e, k, _, ok = _fixed_point(window, Q0, cs)
    return found[0], Q_e, k, ok


def _implicit_step(integ, link: _Link, st: ChainState, saved, n, t, dt, m, Q0,
                   cs: CouplingSettings):
    """Fixed-point iterations on the end-of-step hinge moments from the checkpoint ``saved``
    at t (each iteration restarts there, the backend reading its checkpoint).

    Returns (Q_end, iterations, residual, converged)."""

    def step(Qk):
        _restore(st, saved, link)
        _advance(integ, st, t, dt, m, Q0, Qk)
        acc = integ.loads(st.y, st.status, Qk[0], Qk[1])[:2]
        return link.query(n + 1, t + dt, st.y, acc), True

    return _fixed_point(step, Q0, cs)


def _fixed_point(evaluate, Q0, cs: CouplingSettings):
    """Relaxed fixed-point iterations Q^{k+1} = Q^k + w (Q~(Q^k) - Q^k) from Q^0 = Q0.

    ``evaluate(Q^k) -> (Q~, settled)``: the backend's answer at the window's end state (None:
    the window is gone, stop) and whether the window's other unknowns have settled. Converged
    when settled and ``|Q~ - Q^k| <= atol + rtol |Q~|``. Returns (Q~, iterations, residual,
    converged)."""
    Qk = Q0
    r_prev, w = None, cs.omega
    resid, Qt = math.inf, Q0
    for k in range(1, cs.max_iterations + 1):
        Qt, settled = evaluate(Qk)
        if Qt is None:
            return Qk, k, resid, False
        r = (Qt[0] - Qk[0], Qt[1] - Qk[1])
        resid = math.hypot(*r)
        if settled and resid <= cs.atol + cs.rtol * math.hypot(*Qt):
            return Qt, k, resid, True
        if cs.relaxation == "aitken" and r_prev is not None:
            dr = (r[0] - r_prev[0], r[1] - r_prev[1])
            den = dr[0] ** 2 + dr[1] ** 2
            if den > 0.0:
                w = -w * (r_prev[0] * dr[0] + r_prev[1] * dr[1]) / den
        Qk = (Qk[0] + w * r[0], Qk[1] + w * r[1])
        r_prev = r
    return Qt, cs.max_iterations, resid, False
