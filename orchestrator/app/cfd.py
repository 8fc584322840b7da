"""Running generated OpenFOAM cases locally and ingesting their static-pose loads.

``run_folder(out_dir)`` runs every pose folder listed in ``manifest.csv`` through its
``Allrun`` (one after another, each on N ranks): a folder whose ``status.txt`` says
``finished`` is skipped, an interrupted one continues from its newest written iteration. A
progress bar counts iterations across all runs.

``ingest_poses(out_dir, results)`` turns each case's poses into a pose table: the loads
averaged over the last ``openfoam.average_last`` iterations (their standard deviation and
range kept as the spread), the hinge moments (Q1 about P1 along axis 1, Q2 about P2 along
axis 2, sign convention of the co-simulation: positive drives theta positive), and beside them
the built-in panel model's loads at the same pose and airspeed with the wing held still.
"""

from __future__ import annotations

import logging
import math
import re
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..children import end_session, start_owned, stop, wait_owned
from ..cosim.loop import step_count
from ..errors import SpecError
from ..io.build import chain_of, setup_of
from ..io.fluent_format import safe_name
from ..io.openfoam import SOLVER, TRANSIENT_SOLVER, mesh_of, pose_flow, window_of
from ..io.openfoam_forces import read_forces, read_y_plus
from ..io.openfoam_motion import body_hinge_moments, read_motion_table
from ..io.openfoam_regime import pose_class, regime_of
from ..io.openfoam_window import (  # noqa: F401  (re-exported: the install check)
    INSTALL_HINT,
    OPENFOAM_DIR,
    TOOLS,
    openfoam_missing,
)
from ..io.spec import CaseSpec, OpenFoamSpec, load_case
from ..io.untrusted import read_csv_rows, read_regular_text
from ..uq.time_average import MIN_BATCHES, MSER_BATCH, time_average

MAX_MANIFEST_BYTES = 4 * 2**20
_ITER = re.compile(rb"^Time = ([0-9.eE+-]+)\s*$", re.M)
log = logging.getLogger(__name__)
#: a steady pose whose force varies by less than this fraction of its magnitude over the last
#: ``average_last`` iterations counts as converged even where residualControl is not met (an
#: initial residual normalised by a field that is zero by symmetry, as the normal velocity of
#: a plate at zero incidence, can stall above its tolerance while the loads are fixed)
STATIONARY = 1e-4


@dataclass(frozen=True)
class PoseRun:
    """One pose folder of a generated tree: ``folder`` relative to the tree's root."""

    case_name: str
    pose: str
    folder: str
    iterations: int
    step: float = 1.0


def manifest_runs(out_dir: Path) -> list[PoseRun]:
    """The pose folders of a generated tree, from its ``manifest.csv`` (validated names)."""
    rows = read_csv_rows(Path(out_dir) / "manifest.csv", MAX_MANIFEST_BYTES)
    if not rows or "folder" not in rows[0] or "pose" not in rows[0]:
        raise SpecError(f"{out_dir}/manifest.csv: not an OpenFOAM manifest (no folder/pose "
                        "columns); generate it with `foldwing generate --solver openfoam`")
    runs = []
    for i, r in enumerate(rows, start=2):
        case_name = safe_name(r.get("case_name"), f"manifest.csv line {i}: case_name")
        pose = safe_name(r.get("pose"), f"manifest.csv line {i}: pose")
        if r.get("folder") != f"{case_name}/{pose}":
            raise SpecError(f"{out_dir}/manifest.csv line {i}: folder must be "
                            f"{case_name}/{pose}, got {r.get('folder')!r}")
        try:
            n = int(r.get("iterations [-]", r.get("iterations", "")))
            step = float(r.get("step [s]") or 1.0)
        except ValueError:
            raise SpecError(f"{out_dir}/manifest.csv line {i}: iterations and step must be "
                            "numbers") from None
        if not (n >= 1 and math.isfinite(step) and step > 0):
            raise SpecError(f"{out_dir}/manifest.csv line {i}: iterations must be >= 1 and "
                            "step > 0")
        runs.append(PoseRun(case_name, pose, f"{case_name}/{pose}", n, step))
    return runs


def status_of(folder: Path) -> str:
    """The one-line status of a pose folder ('' when it never ran or ``status.txt`` is blank);
    a ``status.txt`` over 4096 bytes raises :class:`SpecError`."""
    path = folder / "status.txt"
    if not path.is_file():
        return ""
    lines = read_regular_text(path, 4096).strip().splitlines()
    return lines[0][:300] if lines else ""


def _iterations_done(folder: Path, step: float = 1.0) -> int:
    log = folder / "log.pimpleFoam"
    if not log.is_file():
        log = folder / "log.simpleFoam"
    try:
        with open(log, "rb") as fh:
            fh.seek(max(0, log.stat().st_size - 65536))
            found = _ITER.findall(fh.read())
    except OSError:
        return 0
    try:
        return int(round(float(found[-1]) / step)) if found else 0
    except ValueError:
        return 0


def write_status(folder: Path, line: str) -> None:
    """A pose folder's ``status.txt`` replaced atomically by one line (as Allrun does)."""
    from ..watchdog import write_status as replace_line

    replace_line(str(folder / "status.txt"), line)


def run_folder(out_dir: Path, ranks: int | None = None,
               progress: Callable[[int, int, str], None] | None = None) -> list[str]:
    """Run every pose folder of ``out_dir`` (skipping finished ones); one status line each.

    ``progress(done, total, label)`` is called about once a second with the iterations done
    over all runs. Raises :class:`SpecError` when OpenFOAM is missing.
    """
    why = openfoam_missing()
    if why:
        raise SpecError(why)
    if ranks is not None and not (isinstance(ranks, int) and 1 <= ranks <= 4096):
        raise SpecError(f"--ranks: must be an integer in [1, 4096], got {ranks!r}")
    runs = manifest_runs(out_dir)
    total = sum(r.iterations for r in runs)
    lines = []
    done_before = 0
    for r in runs:
        folder = Path(out_dir) / r.folder
        allrun = folder / "Allrun"
        if not allrun.is_file() or allrun.is_symlink():
            raise SpecError(f"{folder}: no Allrun (not a generated pose folder)")
        if status_of(folder).startswith("finished"):
            lines.append(f"{r.folder}: {status_of(folder)} (already)")
            done_before += r.iterations
            continue
        args = [str(allrun.resolve())] + ([str(ranks)] if ranks else [])
        interrupted = "interrupted: foldwing stopped while it ran (run `foldwing cfd run` " \
                      "again to continue)"
        proc = start_owned(args, cwd=folder, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL,
                           status=(folder / "status.txt", interrupted))
        try:
            while wait_owned(proc, 0) is None:
                if progress:
                    progress(done_before + _iterations_done(folder, r.step), total, r.folder)
                time.sleep(0.2)
        except BaseException:   # Ctrl-C, SIGTERM, an error: the run and its solver end now
            stop(proc)
            if not status_of(folder).startswith(("finished", "failed")):
                write_status(folder, interrupted)
            raise
        if end_session(proc) and not status_of(folder).startswith(("finished", "failed")):
            # the keeper was killed (by someone else) and left the solver running
            write_status(folder, f"interrupted: its keeper was killed (exit {proc.returncode}); "
                                 f"the solver was stopped (run `foldwing cfd run` again)")
        status = status_of(folder) or f"failed: Allrun exit {proc.returncode} without a status"
        done_before += r.iterations
        if progress:
            progress(done_before, total, r.folder)
        lines.append(f"{r.folder}: {status}")
    return lines


@dataclass(frozen=True)
class PoseTable:
    """Static-pose results of one case (n poses). Angles [rad], speeds [m/s], forces [N],
    moments [N*m] about P1 in W axes; ``Q`` (n, 2) hinge moments about axes 1 and 2 [N*m].

    ``Q_std``, ``Q_range``: spread over the averaging window (iterations of a steady pose,
    flow time of a transient one); ``Q_se``, ``F_se``: the standard errors of a transient
    pose's mean hinge moments and force (batch means; NaN for a steady pose); ``window``
    (n, 2) [s]: the averaging window;
    ``frequency`` [Hz]: the dominant frequency of its normal force (NaN: none found);
    ``pose_class``: attached, separated-low-ar or separated (what the benchmarks qualify,
    :func:`~orchestrator.io.openfoam_regime.pose_class`);
    ``converged``: a steady pose met residualControl or its loads are stationary
    (:data:`STATIONARY`), a transient one ran its whole window (a pose that is neither is no
    reference); ``y_plus`` (n, 3): min, max and mean y+ of the
    wing's wall cells as OpenFOAM's ``yPlus`` function object last wrote them (NaN: none)."""

    theta: np.ndarray
    airspeed: np.ndarray
    iterations: np.ndarray
    status: list[str]
    solver: list[str]
    pose_class: list[str]
    converged: np.ndarray
    F_w: np.ndarray
    M_w: np.ndarray
    Q: np.ndarray
    Q_std: np.ndarray
    Q_range: np.ndarray
    Q_se: np.ndarray
    F_se: np.ndarray
    window: np.ndarray
    frequency: np.ndarray
    y_plus: np.ndarray
    F_panel_w: np.ndarray
    M_panel_w: np.ndarray
    Q_panel: np.ndarray


def _panel_at(spec: CaseSpec, flow) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Panel-model (F_w [N], M_w [N*m] about P1, (Q1, Q2) [N*m]) of the wing held still at
    the pose, at the pose's airspeed."""
    if flow.airspeed != spec.airspeed:
        spec = spec.replace(airspeed=flow.airspeed)
    backend = setup_of(spec.with_backend("panel")).backend
    q = (flow.theta1, flow.theta2)
    loads = backend.hinge_moments(0.0, q, (0.0, 0.0), (0.0, 0.0))
    RT = chain_of(spec).wing_rotation(np.array(q)).T
    return (RT @ loads.details["force_b"], RT @ loads.details["moment_p1_b"],
            np.array([loads.moment1, loads.moment2]))


@dataclass(frozen=True)
class _Averaged:
    F: np.ndarray
    M: np.ndarray
    Q: np.ndarray
    Q_std: np.ndarray
    Q_range: np.ndarray
    Q_se: np.ndarray
    F_se: np.ndarray
    window: np.ndarray
    frequency: float
    enough: bool      # the run reached its planned length
    note: str
    stationary: bool = False   # steady: the loads stopped changing (see STATIONARY)


def _averaged(h, flow, spec: CaseSpec, kind: str) -> _Averaged:
    """The loads of one pose's history ``h``: steady, the mean of the last ``average_last``
    iterations; transient, the mean after the settling time (the spec's
    ``settle_transits`` plate transits, :mod:`~orchestrator.io.openfoam_regime`) with its
    batch-means standard error (:func:`~orchestrator.uq.time_average.time_average`)."""
    of = spec.openfoam or OpenFoamSpec()
    n = len(h.time)
    nan2 = np.full(2, np.nan)
    if kind == "steady":
        win = slice(max(0, n - of.average_last), n)
        q1, q2 = flow.hinge_moments(h.force[win], h.moment[win])
        qq = np.column_stack([q1, q2])
        F = h.force[win]
        stationary = (n >= of.average_last and float(np.max(np.ptp(F, axis=0)))
                      <= STATIONARY * max(float(np.linalg.norm(F.mean(axis=0))), 1e-300))
        return _Averaged(F.mean(axis=0), h.moment[win].mean(axis=0),
                         qq.mean(axis=0), qq.std(axis=0), np.ptp(qq, axis=0), nan2,
                         np.full(3, np.nan), np.array([h.time[win][0], h.time[-1]], float),
                         math.nan, n >= of.iterations,
                         f"loads stationary to {STATIONARY:g} over the last {of.average_last} "
                         "iterations (residualControl not met)" if stationary else "",
                         stationary)
    w = window_of(spec, flow.U_w)
    keep = h.time > w.settle
    enough = bool(n) and h.time[-1] >= w.end_time - 0.5 * w.delta_t
    if keep.sum() < 2 * MIN_BATCHES * MSER_BATCH:
        raise SpecError(f"{keep.sum()} time steps after the settling time {w.settle:.4g} s: "
                        "too few to average")
    keep = np.flatnonzero(keep)
    f = time_average(h.time[keep], h.force[keep][:, 1], discard=0.0).shedding_frequency
    keep, batches = _whole_periods(h.time[keep], f, w.period, keep)
    t = h.time[keep]
    q1, q2 = flow.hinge_moments(h.force[keep], h.moment[keep])
    stats = [time_average(t, x, discard=0.0, batches=batches) for x in (q1, q2)]
    forces = [time_average(t, h.force[keep][:, i], discard=0.0, batches=batches)
              for i in range(3)]
    qq = np.column_stack([q1, q2])
    note = "" if all(a.independent for a in stats) else \
        "batch means still correlated: the standard error is a lower bound"
    return _Averaged(h.force[keep].mean(axis=0), h.moment[keep].mean(axis=0),
                     np.array([a.mean for a in stats]), qq.std(axis=0), np.ptp(qq, axis=0),
                     np.array([a.standard_error for a in stats]),
                     np.array([a.standard_error for a in forces]), np.array([t[0], t[-1]]),
                     math.nan if f is None else f, enough, note)


def _whole_periods(t: np.ndarray, frequency: float | None, period_estimate: float,
                   index: np.ndarray) -> tuple[np.ndarray, int]:
    """The samples (``index`` of those at times ``t``) and batch count of a transient pose's
    average: with a measured shedding ``frequency``, the last whole number of its periods,
    in batches of whole periods (a batch mean over part of a period keeps the shedding and
    inflates the standard error); without one, batches of about ``period_estimate``."""
    span = t[-1] - t[0]
    if frequency is None or frequency * span < MIN_BATCHES:
        return index, max(MIN_BATCHES, min(20, int(span / period_estimate)))
    periods = int(frequency * span)
    while not any(periods % b == 0 for b in range(MIN_BATCHES, 21)):
        periods -= 1
    batches = max(b for b in range(MIN_BATCHES, 21) if periods % b == 0)
    return index[t >= t[-1] - periods / frequency - 1e-12 * span], batches


def pose_table(case_dir: Path) -> tuple[CaseSpec, PoseTable, list[str]]:
    """The pose table of one generated case folder (``case.yaml`` + ``poseNN/``)."""
    spec = load_case(case_dir / "case.yaml")
    of = spec.openfoam or OpenFoamSpec()
    rows = []
    lines = []
    for k, pose in enumerate(of.poses):
        folder = case_dir / f"pose{k:02d}"
        flow = pose_flow(spec, pose.theta1_deg, pose.theta2_deg, pose.airspeed)
        kind = regime_of(of.regime, flow.U_w)
        F_p, M_p, Q_p = _panel_at(spec, flow)
        status = status_of(folder) if folder.is_dir() else "missing"
        nan3, nan2 = np.full(3, np.nan), np.full(2, np.nan)
        avg = _Averaged(nan3, nan3, nan2, nan2, nan2, nan2, nan3, nan2, math.nan, False, "")
        n = 0
        converged = False
        try:
            h = read_forces(folder)
            n = len(h.time)
            if n:
                avg = _averaged(h, flow, spec, kind)
        except SpecError as exc:
            lines.append(f"{case_dir.name}/{folder.name}: no loads ({exc})")
        else:
            converged = (status.startswith("finished: converged")
                         or status.startswith("finished") and avg.stationary
                         if kind == "steady"
                         else status.startswith("finished") and h.complete and avg.enough)
            done = (status.startswith("finished") and h.complete
                    and (avg.enough or converged))
            planned = f"{of.iterations} iterations" if kind == "steady" else "its flow time"
            notes = "; ".join(x for x in (h.note, avg.note, "" if converged else
                                          "not converged: no reference") if x)
            Q = avg.Q
            se = (f" +- {avg.Q_se[0]:.2g}" if kind != "steady" and n else "")
            lines.append(f"{case_dir.name}/{folder.name}: "
                         + ("complete" if done else f"incomplete ({status or 'never ran'}"
                            f"{'; ' + h.note if h.note else ''}; {n} steps of {planned})")
                         + (f", Q1 {Q[0]:.3f}{se} N*m (panel {Q_p[0]:.3f}), Q2 {Q[1]:.3f} "
                            f"N*m (panel {Q_p[1]:.3f})" if n else "")
                         + (f" [{notes}]" if done and notes else ""))
        y_plus = read_y_plus(folder) if folder.is_dir() else None
        rows.append((flow, n, status, kind, avg, F_p, M_p, Q_p, n > 0 and converged,
                     np.full(3, np.nan) if y_plus is None else np.array(y_plus)))
    aspect = spec.wing.planform.span / spec.wing.planform.root_chord
    table = PoseTable(
        theta=np.array([[r[0].theta1, r[0].theta2] for r in rows]),
        airspeed=np.array([r[0].airspeed for r in rows]),
        iterations=np.array([r[1] for r in rows]),
        status=[r[2] for r in rows],
        solver=[SOLVER if r[3] == "steady" else TRANSIENT_SOLVER for r in rows],
        pose_class=[pose_class(r[0].U_w, aspect) for r in rows],
        converged=np.array([bool(r[8]) for r in rows], dtype=bool),
        F_w=np.array([r[4].F for r in rows]), M_w=np.array([r[4].M for r in rows]),
        Q=np.array([r[4].Q for r in rows]), Q_std=np.array([r[4].Q_std for r in rows]),
        Q_range=np.array([r[4].Q_range for r in rows]),
        Q_se=np.array([r[4].Q_se for r in rows]), F_se=np.array([r[4].F_se for r in rows]),
        window=np.array([r[4].window for r in rows]),
        frequency=np.array([r[4].frequency for r in rows]),
        y_plus=np.array([r[9] for r in rows]).reshape(-1, 3),
        F_panel_w=np.array([r[5] for r in rows]), M_panel_w=np.array([r[6] for r in rows]),
        Q_panel=np.array([r[7] for r in rows]))
    return spec, table, lines


_UNITS = {"theta": "rad", "airspeed": "m/s", "iterations": "1", "F_w": "N", "M_w": "N*m",
          "Q": "N*m", "Q_std": "N*m", "Q_range": "N*m", "Q_se": "N*m", "F_se": "N", "window": "s",
          "frequency": "Hz", "y_plus": "1", "F_panel_w": "N", "M_panel_w": "N*m", "Q_panel": "N*m"}


def write_pose_table(parent: h5py.Group, spec: CaseSpec, table: PoseTable) -> h5py.Group:
    """``parent/<case name>``: one dataset per column of ``table`` (units attribute)."""
    of = spec.openfoam or OpenFoamSpec()
    if spec.name in parent:
        del parent[spec.name]
    g = parent.create_group(spec.name)
    mesh = mesh_of(spec)
    g.attrs.update({"source": "openfoam", "case_id": spec.case_id, "mesh": of.mesh,
                    "spec_yaml": spec.to_yaml(),
                    "cells": mesh.cells, "regime": of.regime,
                    "turbulence_model": of.turbulence_model, "iterations": of.iterations,
                    "average_last": of.average_last,
                    "moments": "about P1 in wing axes W; Q1 about P1 along axis 1, Q2 about "
                               "P2 along axis 2 (positive drives theta positive)"})
    for name, unit in _UNITS.items():
        d = g.create_dataset(name, data=getattr(table, name))
        d.attrs["units"] = unit
    g.create_dataset("status", data=table.status, dtype=h5py.string_dtype())
    g.create_dataset("solver", data=table.solver, dtype=h5py.string_dtype())
    g.create_dataset("pose_class", data=table.pose_class, dtype=h5py.string_dtype())
    g.create_dataset("converged", data=table.converged.astype(np.uint8)).attrs["units"] = "1"
    return g


def motion_history(case_dir: Path, spec: CaseSpec) -> tuple[dict[str, np.ndarray], str]:
    """The prescribed-motion run of a case folder: loads per time step projected on the hinge
    axes of the pose at that time, beside the panel model's along the same motion (the
    folder's ``constant/6DoF.dat`` as OpenFOAM ran it, rates by central differences:
    :func:`~orchestrator.io.openfoam_motion.read_motion_table`). Arrays: ``t`` [s],
    ``theta`` [rad], ``omega`` [rad/s], ``F_b`` [N], ``M_b`` [N*m] (about P1, body axes),
    ``Q``, ``Q_panel`` (n, 2) [N*m]; and the status line."""
    folder = case_dir / "motion"
    h = read_forces(folder)
    traj = read_motion_table(folder / "constant" / "6DoF.dat")
    keep = h.time <= traj.t[-1] + 1e-12
    t = h.time[keep]
    theta, omega = traj.at(t)
    chain = chain_of(spec)
    backend = setup_of(spec.with_backend("panel")).backend
    Q = np.empty((len(t), 2))
    Q_panel = np.empty((len(t), 2))
    for i, (ti, q, qd) in enumerate(zip(t, theta, omega)):
        Q[i] = body_hinge_moments(chain, q, h.force[keep][i], h.moment[keep][i])
        loads = backend.hinge_moments(float(ti), tuple(q), tuple(qd), (0.0, 0.0))
        Q_panel[i] = (loads.moment1, loads.moment2)
    status = status_of(folder) or "never ran"
    m = spec.openfoam.motion
    n_steps = step_count(m.t_end, spec.time.dt / m.substeps)
    done = status.startswith("finished") and h.complete and len(t) >= n_steps
    rms = np.sqrt(np.mean((Q - Q_panel) ** 2, axis=0)) if len(t) else np.full(2, np.nan)
    line = (f"{case_dir.name}/motion: " + ("complete" if done else f"incomplete ({status}"
            f"{'; ' + h.note if h.note else ''})") + f", {len(t)} steps to t = "
            f"{t[-1] if len(t) else 0:.4g} s, RMS CFD - panel: Q1 {rms[0]:.3g} N*m, "
            f"Q2 {rms[1]:.3g} N*m")
    return ({"t": t, "theta": theta, "omega": omega, "F_b": h.force[keep],
             "M_b": h.moment[keep], "Q": Q, "Q_panel": Q_panel}, line)


_MOTION_UNITS = {"t": "s", "theta": "rad", "omega": "rad/s", "F_b": "N", "M_b": "N*m",
                 "Q": "N*m", "Q_panel": "N*m"}


def ingest_poses(out_dir: Path, f: h5py.File) -> list[str]:
    """Every case folder of a generated OpenFOAM tree into ``f['openfoam']``."""
    folders = sorted(p for p in Path(out_dir).iterdir()
                     if p.is_dir() and (p / "case.yaml").is_file())
    if not folders:
        raise SpecError(f"{out_dir}: no case folders (folders with a case.yaml) found")
    lines = []
    parent = f.require_group("openfoam")
    for folder in folders:
        try:
            spec, table, case_lines = pose_table(folder)
        except SpecError as exc:   # one bad case folder: the others are still ingested
            log.warning("%s: skipped (%s)", folder.name, exc)
            continue
        g = write_pose_table(parent, spec, table)
        lines += case_lines
        if spec.openfoam is not None and spec.openfoam.motion is not None:
            try:
                arrays, line = motion_history(folder, spec)
            except SpecError as exc:
                lines.append(f"{folder.name}/motion: no loads ({exc})")
                continue
            m = g.create_group("motion")
            m.attrs["kind"] = spec.openfoam.motion.kind
            m.attrs["moments"] = "Q1 about P1 along axis 1, Q2 about P2 along axis 2 at the " \
                                 "pose of each time; F_b, M_b about P1 in body axes"
            for name, unit in _MOTION_UNITS.items():
                m.create_dataset(name, data=arrays[name]).attrs["units"] = unit
            lines.append(line)
    return lines
