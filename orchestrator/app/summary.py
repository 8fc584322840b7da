"""Figures of merit of one run and the one-paragraph summary printed by ``foldwing run``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cosim.loop import RunResult
from ..cosim.sequences import SEQUENCES
from ..errors import SpecError
from ..io.hdf5 import latch_summary


def energy_balance_residual(result: RunResult) -> float:
    """E(t_end) - E(0) - (drive + aero + joint work) + latch losses [J]; ~0 for a sound run."""
    a = result.arrays
    work = sum(a[k][-1].sum() for k in ("work_drive", "work_aero", "work_joint"))
    latch = sum(e.energy for e in result.events)
    return float(a["energy"][-1] - a["energy"][0] - work + latch)


def figures(result: RunResult) -> dict[str, float | tuple[float, float]]:
    a = result.arrays

    def peak(name):
        v = np.abs(a[name])
        return tuple(float(x) for x in np.nanmax(v, axis=0)) if len(v) else (math.nan,) * 2

    out = {"deploy_time": result.deploy_time, "arrival": result.arrival,
           "peak_torque_drive": peak("torque_drive"),
           "peak_hinge_moment_aero": peak("hinge_moment_aero"),
           "peak_reaction_torque": peak("reaction_torque"),
           "work_drive": tuple(float(x) for x in a["work_drive"][-1]),
           "work_aero": tuple(float(x) for x in a["work_aero"][-1]),
           "energy_residual": energy_balance_residual(result),
           "theta_max_deg": tuple(float(x) for x in np.degrees(np.nanmax(a["theta"], axis=0)))}
    out.update(latch_summary(result))
    return out


def mode_text(spec) -> str:
    """The case's mode with its sequence parameters, e.g. 'staggered, stagger_fraction 0.5'."""
    return ", ".join([str(spec.mode), *(f"{p.name} {getattr(spec, p.name):g}"
                                        for p in SEQUENCES[spec.mode].params)])


def summary_text(spec, result: RunResult, backend: str, out: str) -> str:
    head = (f"{spec.name} ({mode_text(spec)}, {spec.airspeed:g} m/s, {backend} backend, "
            f"{spec.coupling.scheme} coupling, {spec.dynamics} dynamics): {result.outcome}")
    if not len(result.arrays["t"]):   # the backend failed before the first load
        return f"{head}. Nothing was computed. Written to {out}."
    f = figures(result)
    if result.deployed:
        head += f" in {f['deploy_time']:.4f} s"
        head += " (within" if f["deploy_time"] <= spec.time.t_max else " (over"
        head += f" t_max = {spec.time.t_max:g} s)"
    parts = [head + "."]
    for i in (0, 1):
        t_arr = f["arrival"][i]
        if math.isnan(t_arr):
            parts.append(f"Axis {i + 1} did not latch (furthest {f['theta_max_deg'][i]:.1f} deg).")
        else:
            parts.append(f"Axis {i + 1} latched at {t_arr:.4f} s at {f['latch_omega'][i]:.3g} "
                         f"rad/s, the latch absorbing {f['latch_energy'][i]:.3g} J.")
    pt, pq, pr = f["peak_torque_drive"], f["peak_hinge_moment_aero"], f["peak_reaction_torque"]
    parts.append(f"Peak |drive torque| {pt[0]:.3g} / {pt[1]:.3g} N*m, peak |aero hinge moment| "
                 f"{pq[0]:.3g} / {pq[1]:.3g} N*m, peak |lock reaction| {pr[0]:.3g} / {pr[1]:.3g} "
                 f"N*m (axis 1 / axis 2).")
    if "error_estimate" in result.meta:
        parts.append(result.meta["error_estimate"].text())
    if result.meta.get("backend_summary"):
        parts.append(result.meta["backend_summary"] + ".")
    parts.append(f"Energy balance residual {f['energy_residual']:.2e} J. Written to {out}.")
    return " ".join(parts)


def not_deployed_text(spec, theta, arrival) -> str:
    """Why a run that did not fail did not deploy, one line: for each axis, how far it got by
    the end of the run (the angle nearest its deployed angle [deg], against that angle) or when
    it arrived. ``theta`` (n, 2) [rad] and ``arrival`` (2,) [s, nan: never] of the run."""
    theta = np.degrees(np.asarray(theta, dtype=float).reshape(-1, 2))
    parts = []
    for i, js in enumerate((spec.joints.axis1, spec.joints.axis2)):
        if not math.isnan(arrival[i]):
            parts.append(f"axis {i + 1} arrived at {arrival[i]:.3f} s")
            continue
        col = theta[:, i]
        toward = js.deployed_deg >= js.stowed_deg
        far = (np.nanmax(col) if toward else np.nanmin(col)) if len(col) else js.stowed_deg
        parts.append(f"axis {i + 1} reached {far:.1f} of {js.deployed_deg:g} deg")
    return f"not deployed by t_end = {spec.time.end:g} s: {', '.join(parts)}"


@dataclass
class OutcomeCounts:
    """The outcomes of a set of stored cases: how many deployed, did not deploy, failed (or
    are missing), and one line per case that did not deploy or failed (``name: why``)."""

    deployed: int = 0
    not_deployed: int = 0
    failed: int = 0
    lines: list[str] = field(default_factory=list)

    def text(self) -> str:
        return (f"{self.deployed} deployed, {self.not_deployed} not deployed, "
                f"{self.failed} failed")

    def detail(self, limit: int = 10) -> list[str]:
        """At most ``limit`` of the lines, then how many more there are."""
        more = len(self.lines) - limit
        return self.lines[:limit] + ([f"  ... and {more} more"] if more > 0 else [])


def outcome_counts(path, specs) -> OutcomeCounts:
    """Count the outcomes of the cases ``specs`` as stored in the results file ``path`` (a
    case missing there counts as failed)."""
    from ..results import open_results

    counts = OutcomeCounts()
    with open_results(path) as r:
        for spec in specs:
            try:
                info = r.case(spec.case_id)
            except SpecError:
                counts.failed += 1
                counts.lines.append(f"  {spec.name}: not in {path}")
                continue
            if info.outcome.deployed:
                counts.deployed += 1
            elif info.outcome.failed or info.status != "complete":
                counts.failed += 1
                counts.lines.append(f"  {spec.name}: {info.outcome or info.status}")
            else:
                counts.not_deployed += 1
                theta = r.array(spec.case_id, "theta")
                counts.lines.append(f"  {spec.name}: "
                                    f"{not_deployed_text(spec, theta, info.arrival)}")
    return counts


def fluent_lag_lines(cases, max_reason: int = 300) -> list[str]:
    """What the Fluent UDF's one-step lag costs, per case: the explicit coupling-error estimate
    at the Fluent dt (the spec's time.dt), from built-in co-simulations with the spec's backend
    at dt and dt/2, with its order check from dt/4: a quantity not in the asymptotic range at
    this dt gets no number but the verdict 'not asymptotic at this dt' and its observed and
    expected order (:func:`~orchestrator.cosim.error_estimate.richardson`). A case whose
    estimate fails says why in one line (cut to ``max_reason`` characters). The runs of all
    cases go through the batch engine together (:func:`lag_runs`)."""
    from ..cosim.error_estimate import richardson

    lines = []
    counts = {"deployed": 0, "not deployed": 0, "failed or not estimated": 0}
    for spec, runs in zip(cases, lag_runs(cases)):
        try:
            if isinstance(runs, Exception):
                raise runs
            result, fine, finer = runs
            est = richardson(result, fine, spec.time.dt, "explicit", finer)
        except Exception as exc:  # the Fluent cases are written; the estimate is a bonus
            reason = " ".join(str(exc).split())[:max_reason]
            lines.append(f"{spec.name}: no coupling-error estimate ({reason})")
            counts["failed or not estimated"] += 1
            continue
        line = (f"{spec.name} (explicit coupling as in the UDF, {result.meta['backend']} "
                f"backend): {est.text()}")
        if not result.deployed:   # why the deploy time has no estimate
            why = (str(result.outcome) if result.outcome.failed else
                   not_deployed_text(spec, result.arrays["theta"], result.arrival))
            line = f"{line[:-1]}; at the spec's torques the run at dt is {why}."
        elif math.isnan(est.deploy_time) and "deploy time" not in {c.what for c in est.checks}:
            line = f"{line[:-1]}; the run at dt/2 or dt/4 did not deploy by t_end."
        counts["deployed" if result.deployed else "not deployed" if not result.outcome.failed
               else "failed or not estimated"] += 1
        lines.append(line)
    if len(cases) > 1:
        lines.append(f"{len(cases)} cases at the spec's torques in the built-in model: "
                     + ", ".join(f"{n} {k}" for k, n in counts.items()))
    return lines
def lag_runs(cases) -> list:
    """Per case: its explicit runs at dt, dt/2 and dt/4 (``RunResult``), or the exception that
    stopped them. All of them through :func:`~orchestrator.app.batch.run_batch` at once (the
    cases of one dt and wing as one batch); if that raises, case by case, so that one bad case
    costs only its own estimate."""
    from .batch import run_batch
    from .runner import run_case

    def variants(spec):
        base = spec.replace(**{"coupling.scheme": "explicit"})
        return [base] + [base.replace(**{"time.dt": f * spec.time.dt}) for f in (0.5, 0.25)]

    try:
        flat = run_batch([v for spec in cases for v in variants(spec)])
        return [tuple(flat[3 * i:3 * i + 3]) for i in range(len(cases))]
    except Exception:
        out = []
        for spec in cases:
            try:
                out.append(tuple(run_case(v) for v in variants(spec)))
            except Exception as exc:
                out.append(exc)
        return out


