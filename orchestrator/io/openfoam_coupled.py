"""``backend: {kind: openfoam}``: OpenFOAM's pimpleFoam advanced window by window with the
dynamics (two-way coupling; docs/openfoam-coupling.md).

The case is the prescribed-motion case of :mod:`.openfoam` (the same mesh in body axes, the
whole mesh turned as a solid body by ``tabulated6DoFMotion``), generated once by
:func:`~.openfoam.motion_run_files` and meshed by its ``Allrun`` (``FOLDWING_PREPARE_ONLY=1``).
The lifecycle maps onto it as::

    initialize        write and mesh the case; the table holds the stowed pose at t = 0
    advance(t, dt, s) extend constant/6DoF.dat to t (the pose at every CFD step of the window,
                      cubic Hermite in (theta, omega) between the window's end states, the last
                      row = s.q exactly), run pimpleFoam from the latest time folder to t,
                      written only at t; read the loads at t and project them on the hinge
                      axes of the pose s.q (as ingest does)
    write_checkpoint  remember the window start: its time folder, the table, the step index
    read_checkpoint   delete the time folders after it and the forces output started at or
                      after it, cut the table back
    finalize          stop a running solver; remove the temporary case folder

``dt = 0`` (the first call at t = 0 and the one after a latch impact) asks for the loads at
the flow's own time: the flow has not moved, so the answer is the last loads (zero at t = 0:
the solver has not taken a step from the initial uniform flow; its loads then are those of an
impulsive start and appear in the first window's answer). Every solver process runs under the
keeper of :mod:`orchestrator.children` (its whole process tree ends with foldwing, SIGKILL
included). Angles [rad], rates [rad/s], times [s], moments [N*m] positive when they assist
positive joint motion (virtual work).
"""

from __future__ import annotations

import logging
import math
import shutil
import subprocess
import tempfile
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..children import start_owned, stop, wait_owned
from ..cosim.backends import HingeLoads
from ..cosim.lifecycle import BackendSetup, LoadState
from ..errors import SpecError
from .generated import check_out_dir, write_tree
from .openfoam import mesh_of, motion_run_files
from .openfoam_journal import NAME as JOURNAL
from .openfoam_journal import JournalWriter, read_journal
from .openfoam_journal import header as journal_header
from .openfoam_motion import Trajectory, body_hinge_moments, check_layout, motion_table
from .openfoam_window import (
    courant_max,
    failure_reason,
    has_time,
    last_loads,
    openfoam_missing,
    processor_folders,
    remove_forces_from,
    remove_time_folders,
    same_time,
    set_controls,
    solver_env,
    window_controls,
    window_forces,
)
from .spec import CaseSpec

log = logging.getLogger(__name__)
SOLVER = "pimpleFoam"
TOOLS = ("blockMesh", "topoSet", "createBaffles", "transformPoints", SOLVER)
POSE_TOL = 1e-9   # [rad] a dt = 0 call must be at the flow's pose (an impact changes rates)


@dataclass(frozen=True)
class _Mark:
    """Where the flow is: time [s], global CFD step index, table rows, end state, loads."""

    t: float
    index: int
    rows: int
    q: tuple[float, float]
    qd: tuple[float, float]
    loads: tuple[float, float]


@dataclass
class WindowStats:
    """What the solver cost: ``runs`` solver starts (windows and their re-runs), ``cfd_steps``
    CFD time steps taken, ``wall`` [s] in the solver, ``restores`` checkpoints read,
    ``courant_max`` the largest cell Courant number the solver reported, ``replayed``
    windows answered from the journal of a killed run (resume)."""

    runs: int = 0
    cfd_steps: int = 0
    wall: float = 0.0
    restores: int = 0
    courant_max: float = 0.0
    replayed: int = 0

    def text(self, dt: float, substeps: int) -> str:
        per = self.wall / self.runs if self.runs else math.nan
        return (f"OpenFOAM: coupling dt {dt:g} s, {substeps} CFD step(s) per coupling step "
                f"(CFD dt {dt / substeps:g} s, Courant number up to "
                f"{self.courant_max:.3g}); {self.runs} solver runs ({self.restores} "
                f"restores), {self.cfd_steps} CFD steps, {self.wall:.1f} s in the solver "
                f"({per:.2f} s per run)"
                + (f"; {self.replayed} windows replayed from the journal of a killed run"
                   if self.replayed else ""))


def hermite(q0, qd0, q1, qd1, length: float, s: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of the angles [rad] over a window of ``length`` [s] at the
    fractions ``s`` (n,) of it, from (q0, qd0) to (q1, qd1) (rad, rad/s): (n, 2)."""
    s = np.asarray(s, float)[:, None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return (h00 * np.asarray(q0) + h10 * length * np.asarray(qd0) + h01 * np.asarray(q1)
            + h11 * length * np.asarray(qd1))


class OpenFoamBackend:
    """pimpleFoam behind the lifecycle (see the module docstring)."""

    name = "openfoam"

    def __init__(self, spec: CaseSpec, chain, *, substeps: int = 1, ranks: int = 1,
                 window_timeout: float = 600.0, setup_timeout: float = 600.0,
                 folder: str | None = None, keep: bool = False, resume: bool = False):
        check_layout(spec)
        mesh_of(spec)   # a plate the generator meshes (a SpecError now, not at initialize)
        self.spec, self.chain = spec, chain
        self.substeps, self.ranks = int(substeps), int(ranks)
        self.window_timeout, self.setup_timeout = float(window_timeout), float(setup_timeout)
        self.folder_arg, self.keep, self.resume = folder, keep, resume
        if folder and not Path(folder).parent.is_dir():
            raise SpecError(f"backend.folder: folder {Path(folder).parent} does not exist")
        self._journal: JournalWriter | None = None
        self._replay: deque[dict] = deque()
        self._resuming = False
        self.case: Path | None = None
        self.case_spec: CaseSpec | None = None   # the spec of the generated case
        self._root: Path | None = None     # a temporary folder of ours (removed at finalize)
        self.process: subprocess.Popen | None = None
        self.stats = WindowStats()
        self.dt = self.h = math.nan
        self._rows: list[tuple[float, float, float]] = []
        self._at: _Mark | None = None
        self._saved: _Mark | None = None

    @classmethod
    def from_spec(cls, spec: CaseSpec, chain) -> OpenFoamBackend:
        b = spec.backend
        return cls(spec, chain, substeps=b.substeps, ranks=b.ranks,
                   window_timeout=b.window_timeout, setup_timeout=b.setup_timeout,
                   folder=b.folder, keep=b.keep, resume=b.resume)

    # -- lifecycle ------------------------------------------------------------------------
    def initialize(self, setup: BackendSetup) -> None:
        tools = TOOLS + (("decomposePar", "mpirun") if self.ranks > 1 else ())
        why = openfoam_missing(tools)
        if why:
            raise RuntimeError(why)
        if max(abs(x) for x in setup.q0) > POSE_TOL:
            raise SpecError(f"the OpenFOAM case starts at the stowed pose (0, 0); the run "
                            f"starts at {setup.q0} rad")
        self.dt, self.h = setup.dt, setup.dt / self.substeps
        self.stats = WindowStats()
        self._saved = None
        self._rows = [(0.0, 0.0, 0.0)]
        self._at = _Mark(0.0, 0, 1, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
        self.case_spec = self._case_spec(setup)
        first = journal_header(self._identity(), setup.dt, setup.t_end, setup.scheme)
        if self._resumable():
            self.case = Path(self.folder_arg)
            self._replay = read_journal(self.case, first)
            self._journal = JournalWriter(self.case)
            self._resuming = True
            log.info("OpenFOAM: resuming the run in %s (%d journaled calls)", self.case,
                     len(self._replay))
            self._end_replay()
            return
        self.case = self._case_folder()
        files, _ = motion_run_files(self.case_spec, self._trajectory(self.h),
                                    what=f"coupled run ({setup.scheme} coupling)")
        write_tree(self.case, files, ["Allrun"])
        self._prepare()
        # exact restarts: full-precision binary fields, every time folder kept until we
        # delete it, time names that tell contact times apart
        set_controls(self.case, writeFormat="binary", purgeWrite="0", timePrecision="15")
        self._write_table([])
        self._journal = JournalWriter(self.case, first)

    def advance(self, t: float, dt: float, state: LoadState) -> HingeLoads:
        at = self._at
        if at is None or self.case is None:
            raise RuntimeError("the OpenFOAM backend is not initialized")
        if dt <= 0.0 or same_time(t, at.t, self.dt):
            return self._same_time(t, state)
        if not same_time(t - dt, at.t, self.dt):
            raise RuntimeError(f"the window [{t - dt:.9g}, {t:.9g}] s does not start where the "
                               f"flow is (t={at.t:.9g} s)")
        n = max(1, round(dt / self.h))
        s = np.arange(1, n + 1) / n
        theta = hermite(at.q, at.qd, state.q, state.qd, dt, s)
        theta[-1] = state.q
        window = [(at.t + dt * k, float(a), float(b)) for k, (a, b) in zip(s, theta)]
        window[-1] = (t, *window[-1][1:])
        entry = {"op": "advance", "t": t, "dt": dt, "q": list(state.q), "qd": list(state.qd)}
        replaying = bool(self._replay)
        Q = self._replayed_loads(entry) if replaying else self._run(window, n, t, state)
        self._rows[at.rows:] = window
        self._at = _Mark(t, at.index + n, len(self._rows), tuple(state.q), tuple(state.qd), Q)
        self.stats.cfd_steps += n
        if not replaying:
            if self._journal is not None:
                self._journal.add({**entry, "Q": list(Q)})
            keep = [t] + ([self._saved.t] if self._saved is not None else [])
            remove_time_folders(self.case,
                                lambda x: any(same_time(x, k, self.dt) for k in keep), self.dt)
        self._end_replay()
        return HingeLoads(*Q)

    def _run(self, window, n: int, t: float, state: LoadState) -> tuple[float, float]:
        """Run the solver over the window to ``t`` (n CFD steps): the hinge moments at t."""
        at = self._at
        self._write_table(window)
        window_controls(self.case, t, (t - at.t) / n, at.index + n)
        self._run_window(at.t, t)
        h = window_forces(self.case, at.t, self.dt)
        F, M = last_loads(h, t, self.dt)
        if not (np.all(np.isfinite(F)) and np.all(np.isfinite(M))):
            raise RuntimeError(f"divergence: non-finite loads at t={t:.9g} s")
        if not has_time(self.case, t, self.dt):
            raise RuntimeError(f"{SOLVER} wrote no time folder at t={t:.9g} s")
        return body_hinge_moments(self.chain, state.q, F, M)

    def write_checkpoint(self) -> None:
        if self._at is None:
            raise RuntimeError("the OpenFOAM backend is not initialized")
        self._call({"op": "write"})
        self._saved = self._at
        self._end_replay()

    def read_checkpoint(self) -> None:
        saved = self._saved
        if saved is None or self.case is None:
            raise RuntimeError("no checkpoint to read")
        if not self._call({"op": "read"}):
            remove_time_folders(self.case,
                                lambda x: x <= saved.t or same_time(x, saved.t, self.dt),
                                self.dt)
            remove_forces_from(self.case, saved.t, self.dt)
        del self._rows[saved.rows:]
        self._at = saved
        self.stats.restores += 1
        self._end_replay()

    # -- resuming -------------------------------------------------------------------------
    def _resumable(self) -> bool:
        """Resume asked for and the folder holds something (else a fresh start)."""
        if not (self.resume and self.folder_arg):
            return False
        folder = Path(self.folder_arg)
        return folder.is_dir() and any(folder.iterdir())

    def _identity(self) -> str:
        """The case's identity for the journal: its id with ``resume`` and ``keep`` left out
        (a rerun asks to resume; the first run may not have)."""
        data = self.spec.data()
        data["backend"] = {**data["backend"], "resume": False, "keep": False}
        return CaseSpec.model_validate(data).case_id

    def _call(self, entry: dict) -> bool:
        """Journal a checkpoint call, or, while replaying, check that it is the journal's
        next; whether it was replayed."""
        if not self._replay:
            if self._journal is not None:
                self._journal.add(entry)
            return False
        expected = self._replay.popleft()
        if expected != entry:
            raise RuntimeError(f"resume: the run departs from its journal at t="
                               f"{self._at.t:.9g} s ({entry['op']} where the journal has "
                               f"{str(expected.get('op'))[:20]})")
        return True

    def _replayed_loads(self, entry: dict) -> tuple[float, float]:
        """The journaled answer of this advance; its request must be the journal's, bit for
        bit (the dynamics are deterministic)."""
        expected = dict(self._replay.popleft())
        Q = expected.pop("Q", None)
        if expected != entry or not (isinstance(Q, list) and len(Q) == 2):
            raise RuntimeError(f"resume: the run departs from its journal at t={entry['t']:.9g}"
                               " s (the dynamics are not the killed run's: another spec or "
                               "build?)")
        self.stats.replayed += 1
        return float(Q[0]), float(Q[1])

    def _end_replay(self) -> None:
        """Once a resumed run has used up its journal: the case folder back to the flow
        state of the last journaled call (the killed window may have left a time folder or
        forces output of its own)."""
        if not self._resuming or self._replay:
            return
        self._resuming = False
        at, saved = self._at, self._saved
        keep = [at.t] + ([saved.t] if saved is not None else [])
        remove_time_folders(self.case, lambda x: any(same_time(x, k, self.dt) for k in keep),
                            self.dt)
        remove_forces_from(self.case, at.t, self.dt)
        log.info("OpenFOAM: %d windows replayed from the journal; the solver continues from "
                 "t=%.9g s", self.stats.replayed, at.t)

    def finalize(self) -> None:
        try:
            stop(self.process)
        finally:
            self.process = None
            if self._journal is not None:
                self._journal.close()
                self._journal = None
            if self.case is not None:
                log.debug("%s", self.stats.text(self.dt, self.substeps))
            if self._root is not None and not self.keep:
                shutil.rmtree(self._root, ignore_errors=True)
            elif self.case is not None:
                log.info("OpenFOAM case kept in %s", self.case)

    def summary(self) -> str:
        """What the solver did and cost (one sentence, no full stop)."""
        return self.stats.text(self.dt, self.substeps)

    # -- the case folder ------------------------------------------------------------------
    def _case_folder(self) -> Path:
        if self.folder_arg:
            out = Path(self.folder_arg)
            if (out / JOURNAL).is_file():
                raise SpecError(f"backend.folder: {out} holds a coupled run; set backend.resume:"
                                " true to continue it, or give a new folder")
            try:
                check_out_dir(out)
            except SpecError as exc:
                raise SpecError(str(exc).replace("--out:", "backend.folder:", 1)) from None
            self._root = None
            return out
        self._root = Path(tempfile.mkdtemp(prefix="foldwing-openfoam-"))
        return self._root / "case"

    def _case_spec(self, setup: BackendSetup) -> CaseSpec:
        """``spec`` with the moving-mesh run the generator makes (its table is rewritten every
        window) on this backend's ranks."""
        data = self.spec.data()
        of = dict(data.get("openfoam") or {})
        of.update(poses=[], ranks=self.ranks,
                  motion={"kind": "ramp", "t_end": setup.t_end, "substeps": self.substeps})
        data["openfoam"] = of
        return CaseSpec.model_validate(data)

    def _trajectory(self, hold: float) -> Trajectory:
        """The table's rows as a trajectory, the last pose held ``hold`` s beyond the last row
        (the solver's time may pass it by round-off)."""
        rows = np.array(self._rows + [(self._rows[-1][0] + hold, *self._rows[-1][1:])])
        theta = rows[:, [1, 2]]
        return Trajectory(rows[:, 0], theta, np.zeros_like(theta))

    def _write_table(self, window: list[tuple[float, float, float]]) -> None:
        """``constant/6DoF.dat`` (of every processor too): the accepted rows, ``window``."""
        at = self._at
        rows, self._rows = self._rows, self._rows[:at.rows] + window
        try:
            text = motion_table(self._trajectory(self.h))
        finally:
            self._rows = rows
        for root in {self.case, *processor_folders(self.case)}:
            path = root / "constant" / "6DoF.dat"
            if path.parent.is_dir():
                tmp = path.with_name(".6DoF.dat.tmp")
                tmp.write_text(text)
                tmp.replace(path)

    def _prepare(self) -> None:
        """Mesh (and decompose) the case with its own Allrun."""
        env = {**solver_env(), "FOLDWING_PREPARE_ONLY": "1"}
        status = self.case / "status.txt"
        code = self._wait([str((self.case / "Allrun").resolve()), str(self.ranks)],
                          self.setup_timeout, "meshing", env=env)
        line = status.read_text().strip() if status.is_file() else ""
        if code != 0 or not line.startswith("prepared"):
            raise RuntimeError(f"meshing failed: {line or f'Allrun exit {code}'}")

    def _run_window(self, t0: float, t1: float) -> None:
        argv = [SOLVER] if self.ranks == 1 else ["mpirun", "-np", str(self.ranks), SOLVER,
                                                 "-parallel"]
        logfile = self.case / f"log.{SOLVER}"
        start = time.monotonic()
        with open(logfile, "wb") as out:
            code = self._wait(argv, self.window_timeout, f"the window to t={t1:.9g} s",
                              stdout=out, stderr=subprocess.STDOUT, env=solver_env())
        self.stats.runs += 1
        self.stats.wall += time.monotonic() - start
        self.stats.courant_max = max(self.stats.courant_max, courant_max(logfile))
        if code != 0:
            raise RuntimeError(f"{SOLVER} exit {code} in the window [{t0:.9g}, {t1:.9g}] s: "
                               f"{failure_reason(logfile)}")

    def _wait(self, argv: list[str], timeout: float, what: str, **popen) -> int:
        """Run ``argv`` in the case folder as an owned program; its exit code. A timeout or an
        interrupt stops it (and everything it started) before raising."""
        self.process = start_owned(argv, cwd=self.case, **popen)
        try:
            code = wait_owned(self.process, timeout)
            if code is None:
                raise RuntimeError(f"timeout: {argv[0]} ran over {timeout:g} s in {what}")
        finally:
            stop(self.process)
            self.process = None
        return code

    def _same_time(self, t: float, state: LoadState) -> HingeLoads:
        """A dt = 0 call: the loads where the flow is, at the new rates."""
        at = self._at
        if not same_time(t, at.t, self.dt):
            raise RuntimeError(f"asked for the loads at t={t:.9g} s with dt = 0; the flow is at "
                               f"t={at.t:.9g} s")
        if max(abs(a - b) for a, b in zip(state.q, at.q)) > POSE_TOL:
            raise RuntimeError(f"asked for the loads at t={t:.9g} s at the pose {state.q} rad; "
                               f"the mesh is at {at.q} rad")
        self._at = _Mark(at.t, at.index, at.rows, at.q, tuple(state.qd), at.loads)
        return HingeLoads(*at.loads)
