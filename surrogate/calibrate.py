"""Calibration of the panel model to high-fidelity (Fluent) hinge-moment histories.

Three physically meaningful corrections of the built-in panel model (``orchestrator.physics.
aero``, whose kernel is not changed: the corrections act through its options or on its
outputs, here):

``cd90_scale``   s: face-on normal-force coefficient C_D90 = s * C_D90(base), through the
                 kernel's ``cd90`` option (it also refits the post-stall shape, as any cd90);
``cp_shift``     d: the normal force of every strip acts d chords further aft (toward the
                 trailing edge; negative: forward), i.e. the moment -d sum_k c_k N_k e_z is
                 added about P1;
``damping_scale`` k: the rate-dependent part of the pressure loads is scaled,
                 P(q, qd) -> P(q, 0) + k (P(q, qd) - P(q, 0)) (aerodynamic damping and
                 rotational circulation; skin friction is left as it is).

The calibrated hinge moments are ``Q = P0 + d C0 + k (P - P0 + d (C - C0)) + F`` with P, P0
the pressure moments at (q, qd) and (q, 0), C, C0 their cp-shift parts per unit d, F the skin
friction (all at C_D90 = s C_D90(base)): bilinear in (d, k), so only s needs new panel
evaluations.

Fit: ``scipy.optimize.least_squares`` (trust-region reflective, bounds) on the hinge-moment
residuals of the recorded states (theta, omega) of the fitting cases, each axis divided by its
noise level (first the RMS of the data, then re-estimated from the residuals, twice). Confidence
intervals: ``cov = s^2 (J^T J)^-1`` at the solution (J the Jacobian of the weighted residuals,
s^2 = SSR / (m - p)), 95 % with Student's t. They assume independent residuals: for real
time histories (correlated errors) they are optimistic; the held-out error is the honest
figure. Held-out cases are not used in the fit; their RMS errors before (s, d, k = 1, 0, 1) and
after are reported.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from scipy.optimize import least_squares

from orchestrator.cosim.panel_backend import PanelBackend
from orchestrator.cosim.panel_batch import BatchHingeMoments
from orchestrator.errors import SpecError
from orchestrator.io.build import chain_of
from orchestrator.io.spec import CaseSpec
from orchestrator.physics.aero import cached_panel_model

from .model import wing_hash

PARAMS = ("cd90_scale", "cp_shift", "damping_scale")
NOMINAL = {"cd90_scale": 1.0, "cp_shift": 0.0, "damping_scale": 1.0}
BOUNDS = {"cd90_scale": (0.2, 5.0), "cp_shift": (-0.5, 0.5), "damping_scale": (0.0, 10.0)}
UNITS = {"cd90_scale": "1", "cp_shift": "chord", "damping_scale": "1"}
CD90_STEP = 1e-3  # relative step of the cd90_scale finite difference


class CalibratedPanel:
    """The panel model of one wing with the three corrections (batch evaluation).

    ``spec``: a case of the wing (its ``backend: panel`` options give the base model; air and
    joints from it). Airspeed, density and viscosity are per call, so cases at several
    airspeeds share one instance.
    """

    def __init__(self, spec: CaseSpec, chain=None):
        if spec.backend.kind != "panel":
            spec = spec.with_backend("panel")
        self.spec = spec
        self.chain = chain if chain is not None else chain_of(spec)
        base = PanelBackend.from_spec(spec, self.chain)
        self.base_model = base.model
        self.base_cd90 = base.model.cd90
        self.added_mass = spec.backend.added_mass

    @functools.lru_cache(maxsize=16)  # noqa: B019 - a few cd90 values per fit, bounded
    def _evaluator(self, cd90: float, friction: bool, rho: float, mu: float
                   ) -> BatchHingeMoments:
        m = self.base_model
        opts = {**m.options, "cd90": cd90, "skin_friction": friction}
        model = cached_panel_model(m.planform, m.n_chord, m.n_span, **opts)
        return BatchHingeMoments(PanelBackend(self.chain, model, 1.0, rho, mu,
                                              added_mass=False))

    def parts(self, cd90_scale: float, q, qd, V, rho: float, mu: float,
              friction: np.ndarray | None = None) -> dict:
        """P, C at (q, qd), P0, C0 at (q, 0), F: (n,2) each (module docstring); ``friction``:
        F if already known (it does not depend on the parameters)."""
        cd90 = float(cd90_scale) * self.base_cd90
        ev = self._evaluator(cd90, False, rho, mu)
        P, C = ev.moments(q, qd, V, cp_shift_part=True)
        P0, C0 = ev.moments(q, np.zeros_like(np.asarray(qd, dtype=float)), V,
                            cp_shift_part=True)
        F = self.friction(q, qd, V, rho, mu) if friction is None else friction
        return {"P": P, "C": C, "P0": P0, "C0": C0, "F": F}

    def friction(self, q, qd, V, rho, mu) -> np.ndarray:
        """Skin-friction hinge moments (independent of the three parameters)."""
        on = self._evaluator(self.base_cd90, True, rho, mu)
        off = self._evaluator(self.base_cd90, False, rho, mu)
        return on(q, qd, V) - off(q, qd, V)

    @staticmethod
    def combine(parts: dict, cp_shift: float, damping_scale: float) -> np.ndarray:
        d, k = cp_shift, damping_scale
        base = parts["P0"] + d * parts["C0"]
        return base + k * (parts["P"] + d * parts["C"] - base) + parts["F"]

    def moments(self, q, qd, V, rho, mu, params: dict | None = None,
                friction: bool = True) -> np.ndarray:
        """Calibrated hinge moments (n,2) [N*m] (``friction=False``: the pressure part)."""
        p = {**NOMINAL, **(params or {})}
        parts = self.parts(p["cd90_scale"], q, qd, V, rho, mu)
        if not friction:
            parts["F"] = np.zeros_like(parts["F"])
        return self.combine(parts, p["cp_shift"], p["damping_scale"])


class CalibratedPanelBackend:
    """One-state ``hinge_moments`` of a :class:`CalibratedPanel` (for co-simulations with the
    calibrated model, e.g. synthetic high-fidelity data; ~0.3 ms per call)."""

    name = "panel-calibrated"

    def __init__(self, spec: CaseSpec, params: dict, chain=None):
        self.model = CalibratedPanel(spec, chain)
        self.params = {**NOMINAL, **params}
        self.airspeed, self.rho, self.mu = spec.airspeed, spec.air.density, spec.air.viscosity
        self.added_inertia_w = (self.model.base_model.added_mass_matrix(self.rho)
                                if self.model.added_mass else None)

    def hinge_moments(self, t, q, qd, qdd):
        from orchestrator.cosim.backends import HingeLoads

        Q = self.model.moments([q], [qd], [self.airspeed], self.rho, self.mu, self.params)
        return HingeLoads(float(Q[0, 0]), float(Q[0, 1]))


# ------------------------------------------------------------------------------ data
@dataclass
class CaseData:
    name: str
    spec: CaseSpec
    theta: np.ndarray
    omega: np.ndarray
    Q: np.ndarray
    status: str = "complete"

    @property
    def V(self) -> np.ndarray:  # noqa: N802 - the airspeed, as everywhere in the physics
        return np.full(len(self.theta), float(self.spec.airspeed))


def _qualified_poses(name: str, spec, theta, V, Q, status, converged, checked: bool,
                     reference: dict[str, str], refused: list[str]) -> list[CaseData]:
    """The finished, converged poses of a reference class of case ``name``, one data set per
    airspeed; the others are named in ``refused``. ``checked``: the table says which runs
    converged (an older ingest does not: none is qualified then)."""
    from orchestrator.io.openfoam import pose_flow
    from orchestrator.io.openfoam_regime import POSE_CLASSES, pose_class

    qualified = {k for k, why in reference.items() if not why}
    out = []
    # the class from the pose itself (not a stored label): attached or separated
    aspect = spec.wing.planform.span / spec.wing.planform.root_chord
    classes = [pose_class(pose_flow(spec, *np.degrees(t)).U_w, aspect)
               if np.all(np.isfinite(t)) else "unknown" for t in theta]
    if not checked:
        classes = ["unqualified"] * len(status)
    ok = (np.array([x.startswith("finished") for x in status], dtype=bool)
          & np.all(np.isfinite(theta), axis=1) & np.all(np.isfinite(Q), axis=1)
          & np.isfinite(V))
    unconverged = ok & ~converged
    if unconverged.any() and checked:
        refused.append(f"{name}: {int(unconverged.sum())} poses refused (finished "
                       "without converging: residualControl not met, or the "
                       "averaging window cut short)")
    ok &= converged | (not checked)
    for cls in sorted({c for c, k in zip(classes, ok) if k and c not in qualified}):
        n = sum(1 for c, k in zip(classes, ok) if k and c == cls)
        why = reference.get(cls) or ("no benchmark of this class" if cls in
                                     POSE_CLASSES else "ingested before pose "
                                     "classes existed")
        refused.append(f"{name}: {n} {cls} poses refused (not a reference class: "
                       f"{why})")
    ok &= np.array([c in qualified for c in classes], dtype=bool)
    for v in sorted(set(V[ok].tolist())):
        sel = ok & (V == v)
        case = spec if v == spec.airspeed else spec.replace(airspeed=v)
        out.append(CaseData(f"{name}-v{v:g}", case, theta[sel],
                            np.zeros_like(theta[sel]), Q[sel]))
    return out


def _motion_of(name: str, src: str, spec, m, qualified: set[str],
               refused: list[str]) -> list[CaseData]:
    """The prescribed-motion history ``m`` of case ``name`` (a group or None) as a data set,
    when every pose class is a reference (it crosses them all); else named in ``refused``."""
    import h5py

    from orchestrator.io.openfoam_regime import POSE_CLASSES

    out = []
    if isinstance(m, h5py.Group) and qualified != set(POSE_CLASSES):
        refused.append(f"{name}: motion history refused (it crosses every pose "
                       "class; not all are reference)")
    elif isinstance(m, h5py.Group):
        try:
            th, om, Qm = (np.asarray(m[k][()], dtype=float).reshape(-1, 2)
                          for k in ("theta", "omega", "Q"))
        except (KeyError, ValueError, OSError) as exc:
            raise SpecError(f"{src}: unreadable motion history ({exc})") from None
        n = min(len(th), len(om), len(Qm))
        good = (np.all(np.isfinite(th[:n]), axis=1) & np.all(np.isfinite(om[:n]), axis=1)
                & np.all(np.isfinite(Qm[:n]), axis=1))
        if good.sum() >= 5:
            out.append(CaseData(f"{name}-motion", spec, th[:n][good], om[:n][good],
                                Qm[:n][good]))
    return out


def read_openfoam_cases(path, reference: dict[str, str] | None = None,
                        refused: list[str] | None = None) -> list[CaseData]:
    """The ingested OpenFOAM results of a results file (``/openfoam/<case>``): the finished
    static poses of each case as one data set per airspeed (rates zero), and its
    prescribed-motion history when there is one (rates from the trajectory).

    Only qualified runs count: ``reference`` maps each pose class the flat-plate benchmarks
    passed to ``""`` and a failed one to the reason
    (:func:`~orchestrator.io.openfoam_regime.read_reference_classes`); poses of any other
    class, and motion histories unless every class is a reference, are left out and named in
    ``refused``. ``None``: nothing is qualified, a :class:`SpecError`.
    """
    import h5py

    if reference is None:
        raise SpecError(f"{path}: OpenFOAM results calibrate only from qualified runs: give "
                        "the flat-plate benchmarks (--benchmarks benchmarks.csv, from "
                        "`foldwing validate-aero --benchmarks`)")
    refused = [] if refused is None else refused
    qualified = {k for k, why in reference.items() if not why}

    from orchestrator.io.safe_yaml import load_yaml_text
    from orchestrator.io.spec import validate_case

    out = []
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise SpecError(f"{path}: not a readable HDF5 file ({exc})") from None
    with f:
        groups = f.get("openfoam")
        if not isinstance(groups, h5py.Group) or not len(groups):
            raise SpecError(f"{path}: no ingested OpenFOAM results (/openfoam); run "
                            "`foldwing ingest` on the OpenFOAM case folders first")
        for name, g in groups.items():
            src = f"{path} [openfoam {name}]"
            try:
                spec = validate_case(load_yaml_text(str(g.attrs["spec_yaml"]), src), src)
                theta = np.asarray(g["theta"][()], dtype=float).reshape(-1, 2)
                V = np.asarray(g["airspeed"][()], dtype=float).reshape(-1)
                Q = np.asarray(g["Q"][()], dtype=float).reshape(-1, 2)
                status = [str(x) for x in g["status"].asstr()[()]]
                converged = (np.asarray(g["converged"][()], dtype=bool).reshape(-1)
                             if "converged" in g else np.zeros(len(status), dtype=bool))
            except (KeyError, ValueError, OSError, TypeError) as exc:
                raise SpecError(f"{src}: unreadable pose table ({exc})") from None
            if not (len(theta) == len(V) == len(Q) == len(status) == len(converged)):
                raise SpecError(f"{src}: pose table columns differ in length")
            out += _qualified_poses(name, spec, theta, V, Q, status, converged,
                                    "converged" in g, reference, refused)
            out += _motion_of(name, src, spec, g.get("motion"), qualified, refused)
    if not out:
        why = f" ({'; '.join(refused)})" if refused else ""
        raise SpecError(f"{path}: no finished OpenFOAM poses or motion histories of a "
                        f"reference class to fit{why}")
    _one_wing(path, out)
    return out


def _one_wing(path, cases: list[CaseData]) -> None:
    h = wing_hash(cases[0].spec)
    for c in cases[1:]:
        if wing_hash(c.spec) != h:
            raise SpecError(f"{path}: case {c.name} has another wing than {cases[0].name}; "
                            "calibrate one wing at a time")


def read_cases(path, reference: dict[str, str] | None = None,
               refused: list[str] | None = None) -> list[CaseData]:
    """The high-fidelity data of a results file: ingested Fluent histories, else ingested
    OpenFOAM poses and motions of the reference classes (:func:`read_openfoam_cases`)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            has_openfoam = "openfoam" in f and "cases" not in f
            if "cases" in f and "openfoam" in f:
                has_openfoam = not any(str(g.attrs.get("source", "")) == "fluent"
                                       for g in f["cases"].values())
    except OSError:
        has_openfoam = False
    return (read_openfoam_cases(path, reference, refused) if has_openfoam
            else read_fluent_cases(path))


def read_fluent_cases(path) -> list[CaseData]:
    """The ingested Fluent histories of a results file (``source = fluent``)."""
    from orchestrator.io.safe_yaml import load_yaml_text
    from orchestrator.io.spec import validate_case
    from orchestrator.results import Results

    out = []
    with Results(path) as r:
        ingested = r.cases(source="fluent")
        for c in ingested:
            if c.status not in ("complete", "incomplete"):
                continue
            g = r.f["cases"][c.case_id]
            try:
                src = f"{path} [case {c.name}]"
                spec = validate_case(load_yaml_text(g.attrs["spec_yaml"], src), src)
                theta = np.asarray(g["theta"][()], dtype=float).reshape(-1, 2)
                omega = np.asarray(g["omega"][()], dtype=float).reshape(-1, 2)
                Q = np.asarray(g["hinge_moment_aero"][()], dtype=float).reshape(-1, 2)
            except (KeyError, ValueError, OSError) as exc:
                raise SpecError(f"{path}: case {c.name}: unreadable history ({exc})") from None
            n = min(len(theta), len(omega), len(Q))
            ok = np.all(np.isfinite(theta[:n]), axis=1) & np.all(np.isfinite(omega[:n]), axis=1) \
                & np.all(np.isfinite(Q[:n]), axis=1)
            if ok.sum() < 5:
                continue
            out.append(CaseData(c.name, spec, theta[:n][ok], omega[:n][ok], Q[:n][ok],
                                c.status))
    if not out and ingested:
        raise SpecError(f"{path}: none of the {len(ingested)} ingested Fluent cases has a "
                        "history of at least 5 rows: the Fluent runs have not produced output "
                        "yet (run CASE/run.sh or submit.sh, then `foldwing ingest` again)")
    if not out:
        raise SpecError(f"{path}: no ingested Fluent histories (cases with source = fluent); "
                        "run `foldwing ingest` on the Fluent case folders first")
    _one_wing(path, out)
    return out


# ------------------------------------------------------------------------------ fit
@dataclass
class Calibration:
    params: dict
    stderr: dict
    interval: dict
    correlation: np.ndarray
    noise: np.ndarray  # per-axis residual RMS of the fit [N*m]
    n_rows: int
    fit_cases: list[str]
    holdout_cases: list[str]
    errors: dict = field(default_factory=dict)  # set -> {"before": (2,), "after": (2,), ...}
    base_cd90: float = math.nan
    fitted: tuple = PARAMS
    level: float = 0.95
    message: str = ""

    def summary_lines(self) -> list[str]:
        lines = [f"parameters ({int(100 * self.level)} % confidence intervals; base C_D90 "
                 f"{self.base_cd90:.4g}):"]
        for p in PARAMS:
            if p in self.fitted:
                lo, hi = self.interval[p]
                lines.append(f"  {p:14s} = {self.params[p]:+.5f}  [{lo:+.5f}, {hi:+.5f}]  "
                             f"({UNITS[p]}; std {self.stderr[p]:.2g})")
            else:
                lines.append(f"  {p:14s} = {self.params[p]:+.5f}  (fixed)")
        lines.append(f"fit: {len(self.fit_cases)} cases, {self.n_rows} states; residual RMS "
                     f"{self.noise[0]:.4g} / {self.noise[1]:.4g} N*m (axis 1 / 2)")
        for key, e in self.errors.items():
            b, a = e["before"], e["after"]
            lines.append(f"{key} ({e['cases']} cases): RMS hinge-moment error axis 1 "
                         f"{b[0]:.4g} -> {a[0]:.4g} N*m, axis 2 {b[1]:.4g} -> {a[1]:.4g} N*m "
                         f"(before -> after; {e['pct_before'][0]:.2f} -> "
                         f"{e['pct_after'][0]:.2f} %, {e['pct_before'][1]:.2f} -> "
                         f"{e['pct_after'][1]:.2f} % of range)")
        return lines


def _subsample(c: CaseData, max_rows: int) -> tuple[np.ndarray, ...]:
    n = len(c.theta)
    idx = np.unique(np.linspace(0, n - 1, min(n, max_rows)).round().astype(int))
    return c.theta[idx], c.omega[idx], c.Q[idx], c.V[idx]


def default_holdout(names: list[str]) -> list[str]:
    """Every third case (sorted), starting with the second; none with fewer than 2 cases."""
    s = sorted(names)
    if len(s) < 2:
        return []
    if len(s) < 4:
        return [s[-1]]
    return s[1::3]


class _Dataset:
    """Rows of several cases, grouped by flow conditions (airspeed, rho, mu)."""

    def __init__(self, model: CalibratedPanel, cases: list[CaseData], max_rows: int):
        self.model = model
        self.groups = []
        for c in cases:
            th, om, Q, V = _subsample(c, max_rows)
            rho, mu = c.spec.air.density, c.spec.air.viscosity
            self.groups.append((th, om, V, rho, mu, Q, model.friction(th, om, V, rho, mu)))
        self.Q = np.concatenate([g[5] for g in self.groups])
        self.evaluations = 0

    @functools.lru_cache(maxsize=8)  # noqa: B019
    def parts(self, cd90_scale: float) -> dict:
        self.evaluations += 1
        ps = [self.model.parts(cd90_scale, th, om, V, rho, mu, F)
              for th, om, V, rho, mu, _, F in self.groups]
        return {k: np.concatenate([p[k] for p in ps]) for k in ps[0]}

    def predict(self, p: dict) -> np.ndarray:
        return CalibratedPanel.combine(self.parts(float(p["cd90_scale"])), p["cp_shift"],
                                       p["damping_scale"])


def _fit_choice(cases: list[CaseData], holdout, fit_params) -> tuple[list, tuple, list]:
    """(held-out names, fitted parameters, fit cases), checked: every held-out name is a
    case, the parameters a non-empty subset of :data:`PARAMS`, a case left to fit."""
    names = [c.name for c in cases]
    holdout = default_holdout(names) if holdout is None else list(holdout)
    unknown = sorted(set(holdout) - set(names))
    if unknown:
        raise SpecError(f"--holdout: no case named {unknown[0]!r} (cases: {', '.join(names)})")
    fit_params = tuple(fit_params)
    bad = [p for p in fit_params if p not in PARAMS]
    if bad or not fit_params:
        raise SpecError(f"--params: must be a non-empty subset of {', '.join(PARAMS)}, got "
                        f"{', '.join(bad) or 'nothing'}")
    fit_cases = [c for c in cases if c.name not in holdout]
    if not fit_cases:
        raise SpecError("--holdout: every case is held out; nothing left to fit")
    return holdout, fit_params, fit_cases


def _jacobian(data, p: dict, fit_params: tuple, sigma: np.ndarray) -> np.ndarray:
    """d(residual / sigma) / d(parameter), one column per fitted parameter at ``p``: the
    moments are linear in all but ``cd90_scale`` (differenced with CD90_STEP)."""
    cols = []
    for name in fit_params:
        if name == "cd90_scale":
            h = CD90_STEP * max(abs(p[name]), 1.0)
            p2 = {**p, name: p[name] + h}
            cols.append(((data.predict(p2) - data.predict(p)) / h / sigma).ravel())
        elif name == "cp_shift":
            parts = data.parts(float(p["cd90_scale"]))
            d = parts["C0"] + p["damping_scale"] * (parts["C"] - parts["C0"])
            cols.append((d / sigma).ravel())
        else:
            parts = data.parts(float(p["cd90_scale"]))
            base = parts["P0"] + p["cp_shift"] * parts["C0"]
            d = parts["P"] + p["cp_shift"] * parts["C"] - base
            cols.append((d / sigma).ravel())
    return np.column_stack(cols)


def calibrate(cases: list[CaseData], *, holdout: list[str] | None = None,
              fit_params=PARAMS, max_rows: int = 300, level: float = 0.95) -> Calibration:
    """Fit the corrections to the histories (module docstring)."""
    holdout, fit_params, fit_cases = _fit_choice(cases, holdout, fit_params)
    model = CalibratedPanel(fit_cases[0].spec)
    data = _Dataset(model, fit_cases, max_rows)
    m = data.Q.size
    if m <= len(fit_params):
        raise SpecError(f"{m} data values for {len(fit_params)} parameters: too few")

    def full(x) -> dict:
        p = dict(NOMINAL)
        p.update({name: float(v) for name, v in zip(fit_params, x)})
        return p

    sigma = np.sqrt((data.Q ** 2).mean(axis=0)) + 1e-12

    def fun(x):
        return ((data.predict(full(x)) - data.Q) / sigma).ravel()

    def jac(x):
        return _jacobian(data, full(x), fit_params, sigma)

    x0 = np.array([NOMINAL[p] for p in fit_params])
    lb = np.array([BOUNDS[p][0] for p in fit_params])
    ub = np.array([BOUNDS[p][1] for p in fit_params])
    res = None
    for _ in range(2):  # fit; re-estimate the per-axis noise from the residuals; refit
        res = least_squares(fun, x0, jac=jac, bounds=(lb, ub), x_scale="jac", xtol=1e-10,
                            ftol=1e-10, gtol=1e-10)
        x0 = res.x
        r = data.predict(full(res.x)) - data.Q
        sigma = np.sqrt((r ** 2).mean(axis=0)) + 1e-12 * np.abs(data.Q).max()
    res.fun = fun(res.x)
    J = jac(res.x)
    dof = m - len(fit_params)
    s2 = float(res.fun @ res.fun) / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((len(fit_params),) * 2, np.inf)
    se = np.sqrt(np.abs(np.diag(cov)))
    t = float(stats.t.ppf(0.5 + level / 2, dof))
    p_hat = full(res.x)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    cal = Calibration(
        params=p_hat,
        stderr={n: float(se[i]) for i, n in enumerate(fit_params)},
        interval={n: (p_hat[n] - t * float(se[i]), p_hat[n] + t * float(se[i]))
                  for i, n in enumerate(fit_params)},
        correlation=corr, noise=np.sqrt(((data.predict(p_hat) - data.Q) ** 2).mean(axis=0)),
        n_rows=len(data.Q), fit_cases=[c.name for c in fit_cases], holdout_cases=holdout,
        base_cd90=model.base_cd90, fitted=fit_params, level=level,
        message=f"{res.message} ({data.evaluations} panel evaluations of the data)")
    cal.errors["fit cases"] = _errors(model, fit_cases, p_hat)
    held = [c for c in cases if c.name in holdout]
    if held:
        cal.errors["held-out cases"] = _errors(model, held, p_hat)
    return cal


def _errors(model: CalibratedPanel, cases: list[CaseData], p: dict) -> dict:
    """RMS hinge-moment errors of the nominal and the calibrated model over all rows."""
    before, after, Qs = [], [], []
    for c in cases:
        rho, mu = c.spec.air.density, c.spec.air.viscosity
        before.append(model.moments(c.theta, c.omega, c.V, rho, mu, NOMINAL) - c.Q)
        after.append(model.moments(c.theta, c.omega, c.V, rho, mu, p) - c.Q)
        Qs.append(c.Q)
    b, a, Q = (np.concatenate(x) for x in (before, after, Qs))
    rng = np.ptp(Q, axis=0)
    rng = np.where(rng > 0, rng, 1.0)
    rb, ra = np.sqrt((b ** 2).mean(axis=0)), np.sqrt((a ** 2).mean(axis=0))
    return {"cases": len(cases), "names": [c.name for c in cases], "before": rb, "after": ra,
            "pct_before": 100 * rb / rng, "pct_after": 100 * ra / rng}
