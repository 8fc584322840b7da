"""``foldwing ingest``: Fluent runs back from the cluster into the same HDF5 layout.

Each case folder (as written by ``foldwing generate``) holds ``case.yaml`` (the resolved spec),
``hinge_history.csv`` (written every step by our motion UDF: ``t, theta1, theta2, omega1,
omega2, hinge_moment_1, hinge_moment_2, torque_1, torque_2, locked_1, locked_2``, SI) and
optionally Fluent report files ``*.out`` (a quoted title line, a line of quoted column names,
optionally the same names in parentheses, then one row of numbers per step). They become case
groups ``/cases/fluent-<case_id>`` with ``source = fluent``:

* ``theta``, ``omega``, ``hinge_moment_aero``, ``torque_drive`` as recorded; ``alpha`` by
  central differences of omega; ``energy`` and the work integrals (trapezoidal rule) from the
  spec's dynamics; latch events at the first row where an axis is locked at its deployed angle
  (step resolution); ``reaction_torque`` is not recorded by the UDF (nan);
* report-file columns under ``fluent_reports/<file stem>/<column>``. Fluent's own loads,
  ``fw-loads.out`` (force and moment about P1 and P2 of the wing and plate zones, every step;
  earlier attempts of a restarted run kept by ``run.sh`` as ``fw-loads.out.1``, ``.2``, ...)
  are merged (the last row of a time step wins) and cross-checked against the UDF: the hinge
  moments recomputed from them at the UDF's recorded angles must equal the history's
  ``hinge_moment_1/2`` (attrs ``report_check`` = ok / mismatch / not checked and
  ``report_check_detail``; a mismatch is flagged in the summary line);
* ``status.txt`` (one line, written by ``run.sh``): anything but ``complete: ...`` (a failed,
  interrupted or still running run) makes the case ``incomplete`` with that line as reason.

After a restart the UDF replays steps, so a time that does not increase replaces the rows
from that time on (the last row written for a time wins). A malformed, truncated or partial
history keeps its good rows; the case is stored with
``status = incomplete`` and the ``reason``, and so is a case whose history or report file is
not a regular file (a FIFO, a device, a folder, a symlink loop), is larger than its cap or is
not a report file; the other cases go on. A history whose header is wrong is refused with a
one-line error naming the file and line. Report column and file names are reduced to
``[A-Za-z0-9_-]`` and made distinct. The results file is rewritten atomically: groups of other
cases are left exactly as they were.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import h5py
import numpy as np

from ..cosim.history import work_integral
from ..cosim.outcome import Outcome, Verdict
from ..errors import SpecError
from ..io.build import chain_of, dynamics_of, joints_of
from ..io.csv_columns import column
from ..io.fluent import zone_reference_points
from ..io.fluent_releases import REPORT_FILE, REPORTS
from ..io.hdf5 import atomic_h5, write_attrs, write_channels, write_events, write_summary
from ..io.safe_yaml import load_yaml_file
from ..io.spec import CaseSpec, validate_case
from ..io.untrusted import read_regular_text, unique_names

HISTORY = "hinge_history.csv"
STATUS = "status.txt"
REPORT_RTOL = 1e-3   # of the largest |hinge moment| of the history (report files: ~12 digits)
HISTORY_UNITS = {"t": "s", "theta1": "rad", "theta2": "rad", "omega1": "rad/s",
                 "omega2": "rad/s", "hinge_moment_1": "N*m", "hinge_moment_2": "N*m",
                 "torque_1": "N*m", "torque_2": "N*m", "locked_1": "-", "locked_2": "-"}
HISTORY_COLUMNS = [column(k, u) for k, u in HISTORY_UNITS.items()]   # the UDF's header
LEGACY_HISTORY_COLUMNS = list(HISTORY_UNITS)   # older UDFs: no units (still read)
MAX_HISTORY_BYTES = 256 * 2 ** 20
MAX_REPORT_BYTES = 64 * 2 ** 20
MAX_REPORT_COLUMNS = 256
MAX_REPORT_FILES = 64


def read_history(path: Path) -> tuple[np.ndarray, str | None]:
    """Rows of ``hinge_history.csv`` (n, 11) up to the first bad one, and why it stopped."""
    text = read_regular_text(path, MAX_HISTORY_BYTES)
    lines = text.split("\n")
    header = lines[0].strip().split(",") if lines else []
    if header not in (HISTORY_COLUMNS, LEGACY_HISTORY_COLUMNS):
        raise SpecError(f"{path}:1: wrong header: expected {','.join(HISTORY_COLUMNS)}, "
                        f"got {lines[0][:120]!r}")
    rows, problem = [], None
    body = lines[1:]
    for k, line in enumerate(body, start=2):
        is_last = k == len(body) + 1
        if is_last and line == "":
            break  # the file ends with a newline: complete
        if is_last:
            problem = f"line {k}: truncated row (no end of line)"
            break
        fields = line.strip().split(",")
        if len(fields) != len(HISTORY_COLUMNS):
            problem = f"line {k}: expected {len(HISTORY_COLUMNS)} fields, got {len(fields)}"
            break
        try:
            values = [float(x) for x in fields]
        except ValueError:
            problem = f"line {k}: not a number"
            break
        if not all(math.isfinite(v) for v in values):
            problem = f"line {k}: non-finite value"
            break
        while rows and values[0] <= rows[-1][0] + 1e-12:
            rows.pop()  # a restart replays steps: the last row written for a time wins
        rows.append(values)
    return np.array(rows, dtype=float).reshape(-1, len(HISTORY_COLUMNS)), problem


def read_report_file(path: Path) -> tuple[list[str], np.ndarray, str | None]:
    """Columns of a Fluent report file (``.out``): names, rows (n, k), and why it stopped."""
    lines = read_regular_text(path, MAX_REPORT_BYTES).splitlines()
    if len(lines) < 2:
        raise SpecError(f"{path}:2: not a Fluent report file (no column-name line)")
    names = re.findall(r'"([^"]*)"', lines[1])
    if not names:
        raise SpecError(f"{path}:2: not a Fluent report file (expected quoted column names)")
    if len(names) > MAX_REPORT_COLUMNS:
        raise SpecError(f"{path}:2: {len(names)} columns, more than {MAX_REPORT_COLUMNS}")
    start = 3 if len(lines) > 2 and lines[2].lstrip().startswith("(") else 2
    rows, problem = [], None
    for k, line in enumerate(lines[start:], start=start + 1):
        if not line.strip():
            continue
        try:
            values = [float(x) for x in line.split()]
        except ValueError:
            problem = f"line {k}: not a number"
            break
        if len(values) != len(names):
            problem = f"line {k}: expected {len(names)} columns, got {len(values)}"
            break
        rows.append(values)
    return names, np.array(rows, dtype=float).reshape(-1, len(names)), problem


def read_loads(folder: Path) -> tuple[list[str], np.ndarray, list[str]] | None:
    """Fluent's ``fw-loads.out`` and the parts run.sh kept of earlier attempts, merged in
    order (the last row of a time step wins); None when there is none. Returns the column
    names, the rows and the problems met."""
    parts = sorted((p for p in folder.glob(f"{REPORT_FILE}.out.*") if p.suffix[1:].isdigit()),
                   key=lambda p: int(p.suffix[1:]))
    current = folder / f"{REPORT_FILE}.out"
    parts += [current] if current.is_file() else []
    if not parts:
        return None
    names, rows, problems = None, {}, []
    for part in parts:
        cols, data, problem = read_report_file(part)
        if problem:
            problems.append(f"{part.name}: {problem}")
        if names is None:
            names = cols
        elif cols != names:
            problems.append(f"{part.name}: other columns than {parts[0].name}")
            continue
        for row in data:
            rows[int(round(row[0]))] = row   # column 0: Fluent's "Time Step"
    data = np.array([rows[k] for k in sorted(rows)]).reshape(-1, len(names))
    return names, data, problems


def check_reports(spec: CaseSpec, h: np.ndarray, names: list[str],
                  rows: np.ndarray) -> tuple[str, str]:
    """Hinge moments from Fluent's report definitions vs the UDF's history: (verdict, detail).

    Q2 = a2 . (M_wing(P2) + M_plate(P2)); Q1 = a1(theta2) . (M_wing(P1_0) + (P1_0 - P1) x F_wing)
    with P1_0 the stowed P1 (the report's moment centre) and P1, a1 at the history's angles."""
    need = ["Time Step", *(r[0] for r in REPORTS)]
    missing = sorted(set(need) - set(names))
    if missing:
        return "not checked", f"{REPORT_FILE}.out lacks the columns {missing}"
    col = {n: rows[:, names.index(n)] for n in names}
    dt = spec.time.dt
    steps = col["Time Step"] if "flow-time" not in col else col["flow-time"] / dt
    by_step = {int(round(t / dt)): i for i, t in enumerate(h[:, 0])}
    pairs = [(j, by_step[int(round(s))]) for j, s in enumerate(steps)
             if int(round(s)) in by_step]
    if not pairs:
        return "not checked", "no time step of the report file is in the history"

    def vec(zone, q, point=""):
        return np.column_stack([col[f"fw-{zone}-{q}{a}{point}"] for a in "xyz"])

    chain = chain_of(spec)
    p1_0 = zone_reference_points(spec)["wing"]
    Fw, Mw1 = vec("wing", "f"), vec("wing", "m", "-p1")
    Mw2, Mp2 = vec("wing", "m", "-p2"), vec("plate", "m", "-p2")
    dq = np.zeros((len(pairs), 2))
    for n, (j, i) in enumerate(pairs):
        pose = chain.pose(h[i, 1:3])
        q1 = pose.a1_b @ (Mw1[j] + np.cross(p1_0 - pose.P1_b, Fw[j]))
        q2 = chain.a2_b @ (Mw2[j] + Mp2[j])
        dq[n] = np.array([q1, q2]) - h[i, 5:7]
    worst = np.abs(dq).max(axis=0)
    tol = REPORT_RTOL * max(float(np.abs(h[:, 5:7]).max()), 1e-9)
    detail = (f"max |dQ| = {worst[0]:.3g} / {worst[1]:.3g} N*m over {len(pairs)} steps "
              f"(tolerance {tol:.3g} N*m)")
    return ("ok" if (worst <= tol).all() else "mismatch"), detail


def _arrays(spec: CaseSpec, h: np.ndarray) -> tuple[dict[str, np.ndarray], list[tuple]]:
    n = len(h)
    t = h[:, 0]
    theta, omega = h[:, 1:3], h[:, 3:5]
    Q, tau = h[:, 5:7], h[:, 7:9]
    locked = h[:, 9:11] > 0.5
    deployed = np.array([j.deployed for j in joints_of(spec)])   # rad
    at_latch = locked & (np.abs(theta - deployed) < 1e-6)
    status = np.where(at_latch, 2, np.where(locked, 0, 1)).astype(np.int8)
    dyn = dynamics_of(spec)
    energy = np.array([dyn.energy(*theta[i], *omega[i]) for i in range(n)])

    def work(torque):
        return work_integral(torque * omega, t)

    gravity = np.array([dyn.gravity(*theta[i]) for i in range(n)]).reshape(n, 2)
    alpha = np.gradient(omega, t, axis=0) if n > 2 else np.zeros_like(omega)
    nan2 = np.full((n, 2), np.nan)
    arrays = {"t": t, "theta": theta, "omega": omega, "alpha": alpha, "hinge_moment_aero": Q,
              "torque_drive": tau, "torque_joint": np.zeros((n, 2)), "reaction_torque": nan2,
              "joint_status": status, "work_drive": work(tau), "work_aero": work(Q),
              "work_joint": np.zeros((n, 2)), "work_gravity": work(-gravity), "energy": energy,
              "coupling_iterations": np.ones(n, dtype=np.int32),
              "coupling_residual": np.zeros(n)}
    events = []
    for i in (0, 1):
        idx = np.flatnonzero(at_latch[:, i])
        if len(idx):
            k = idx[0]
            w_before = omega[k - 1, i] if k > 0 else 0.0
            events.append((t[k], i, "latch", w_before, math.nan))   # axis index 0/1
    return arrays, events


def _history_of(folder: Path) -> tuple[np.ndarray, list[str]]:
    """The UDF's history rows of a case folder (none if the file is missing or unreadable
    past its header) and why it is incomplete."""
    history = folder / HISTORY
    reasons = []
    if history.exists() or history.is_symlink():
        try:
            h, problem = read_history(history)
        except SpecError as exc:
            if ":1: wrong header" in str(exc):
                raise
            h, problem = np.zeros((0, len(HISTORY_COLUMNS))), str(exc).split(": ", 1)[-1]
        if problem:
            reasons.append(f"{history.name}: {problem}")
    else:
        h = np.zeros((0, len(HISTORY_COLUMNS)))
        reasons.append(f"{HISTORY} is missing")
    return h, reasons


def _store_reports(folder: Path, spec, h: np.ndarray, g: h5py.Group, reasons: list[str]) -> str:
    """Fluent's report files of a case folder into ``g/fluent_reports``, the loads report
    checked against the UDF's hinge moments (``report_check``); problems are appended to
    ``reasons``. Returns the check's words for the status line ("" without a loads report)."""
    reports = sorted(p for p in folder.glob("*.out") if p.stem != REPORT_FILE)
    if len(reports) > MAX_REPORT_FILES:
        reasons.append(f"{len(reports)} report files, only the first {MAX_REPORT_FILES} read")
    parsed = []
    for out in reports[:MAX_REPORT_FILES]:
        try:
            parsed.append((out.stem, *read_report_file(out)))
        except SpecError as exc:
            reasons.append(f"{out.name[:80]}: {str(exc).split(': ', 1)[-1]}")
    check = ""
    try:
        loads = read_loads(folder)
    except SpecError as exc:
        loads = None
        reasons.append(f"{REPORT_FILE}.out: {str(exc).split(': ', 1)[-1]}")
    if loads is not None:
        names, rows, problems = loads
        parsed.append((REPORT_FILE, names, rows, "; ".join(problems) or None))
        verdict, detail = check_reports(spec, h, names, rows) if len(h) else (
            "not checked", "no history rows")
        write_attrs(g, {"report_check": verdict, "report_check_detail": detail})
        check = f"; Fluent reports vs UDF hinge moments: {verdict.upper()}, {detail}"
    stems = unique_names([p[0] for p in parsed], "report")
    for stem, (_, names, rows, problem) in zip(stems, parsed):
        rg = g.require_group("fluent_reports").create_group(stem)
        for j, col in enumerate(unique_names(names)):
            rg.create_dataset(col, data=rows[:, j])
        if problem:
            reasons.append(f"{stem[:80]}.out: {problem}")
    return check


def _run_status(folder: Path) -> str:
    """The first line of the folder's run status file ("complete" without one)."""
    status = "complete"
    if (folder / STATUS).exists():
        try:
            status = read_regular_text(folder / STATUS, 64 * 2 ** 10).strip().split("\n")[0]
        except SpecError as exc:
            status = f"unknown ({str(exc).split(': ', 1)[-1]})"
    return status


def ingest_case(folder: Path, parent: h5py.Group) -> str:
    """One Fluent case folder into ``parent`` (the /cases group); returns a one-line status."""
    spec_path = folder / "case.yaml"
    spec = validate_case(load_yaml_file(spec_path), str(spec_path))
    h, reasons = _history_of(folder)
    arrays, events = _arrays(spec, h)
    arrival = [math.nan, math.nan]
    for t_e, axis, *_ in events:
        arrival[axis] = t_e
    deployed = not any(math.isnan(a) for a in arrival)
    t_last = arrays["t"][-1] if len(h) else 0.0
    if not deployed and t_last < spec.time.end - 0.5 * spec.time.dt and not reasons:
        reasons.append(f"history ends at t = {t_last:.6g} s before t_end = {spec.time.end:g} s")
    key = f"fluent-{spec.case_id}"
    if key in parent:
        del parent[key]
    g = parent.create_group(key)
    g.attrs["status"] = "running"
    outcome = Outcome(Verdict.DEPLOYED if deployed else Verdict.NOT_DEPLOYED)
    write_attrs(g, {"case_id": spec.case_id, "name": spec.name, "mode": spec.mode,
                    "airspeed": float(spec.airspeed), "source": "fluent", "backend": "fluent",
                    "coupling": "explicit (Fluent motion UDF)", "spec_yaml": spec.to_yaml(),
                    "outcome": str(outcome),
                    "deploy_time": max(arrival) if deployed else math.nan,
                    "arrival": np.array(arrival), "nonconverged_steps": 0,
                    "latch_omega": np.array([_first(events, i, 3) for i in (0, 1)]),
                    "latch_energy": np.array([math.nan, math.nan]),
                    "folder": folder.name})
    write_channels(g, arrays)
    g["alpha"].attrs["note"] = "central differences of the recorded omega"
    g["reaction_torque"].attrs["note"] = "not recorded by the motion UDF"
    write_events(g, [(t_e, axis + 1, *rest) for t_e, axis, *rest in events])
    check = _store_reports(folder, spec, h, g, reasons)
    status = _run_status(folder)
    write_attrs(g, {"run_status": status[:300]})
    if not status.startswith("complete"):
        reasons.insert(0, f"run {status[:300]}")
    if reasons:
        write_attrs(g, {"reason": "; ".join(reasons)})
        g.attrs["status"] = "incomplete"
        return f"{spec.name}: incomplete ({'; '.join(reasons)}), {len(h)} rows kept{check}"
    g.attrs["status"] = "complete"
    return f"{spec.name}: {len(h)} rows, {g.attrs['outcome']}{check}"


def _first(events, axis, field):
    for e in events:
        if e[1] == axis:
            return e[field]
    return math.nan


def is_complete(line: str) -> bool:
    """Whether a status line of :func:`ingest_case` reports a complete history."""
    name, sep, rest = line.partition(": ")
    return bool(sep) and not rest.startswith("incomplete (")


def ingest(fluent_dir: Path, out: Path, update: bool = True) -> list[str]:
    """Every case folder of ``fluent_dir`` into ``out`` (created, or updated atomically; a new
    file replaces it unless ``update``). Hold the writer lock of ``out``
    (:func:`~orchestrator.io.ownership.results_writer`)."""
    folders = sorted(p for p in fluent_dir.iterdir()
                     if p.is_dir() and (p / "case.yaml").is_file()) \
        if fluent_dir.is_dir() else []
    if not folders:
        raise SpecError(f"{fluent_dir}: no case folders (folders with a case.yaml) found")
    with atomic_h5(out, update=update) as f:
        lines = [ingest_case(folder, f.require_group("cases")) for folder in folders]
        write_summary(f)
    return lines
