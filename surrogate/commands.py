"""The ``foldwing surrogate build|check`` and ``foldwing calibrate`` commands.

``orchestrator/cli.py`` parses the arguments and calls these lazily; they return the exit
code (0 success, 1 a check failed) and raise :class:`SpecError` for bad input (exit 2).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import yaml

from orchestrator.errors import SpecError
from orchestrator.io.safe_yaml import dump_yaml

from .build import DEFAULT_COUNTS


def parse_counts(text: str | None) -> tuple[int, ...]:
    if text is None:
        return DEFAULT_COUNTS
    try:
        counts = tuple(int(x) for x in text.split(","))
    except ValueError:
        counts = ()
    if len(counts) != 4 or any(not (2 <= c <= 1001) for c in counts):
        raise SpecError(f"--grid: four point counts N1,N2,N3,N4 (theta1, theta2, phi, chi), "
                        f"each 2..1001 and odd (friction on every second node), got {text!r}")
    if any(c % 2 == 0 for c in counts):
        raise SpecError(f"--grid: point counts must be odd (friction is sampled on every second "
                        f"node), got {text!r}")
    return counts


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in np.ravel(v)) + "]"


def validation_lines(s) -> list[str]:
    lines = []
    for name, v in s.validation.items():
        n = len(v["states"])
        lines.append(f"validation {name}: {n} held-out states (seed {v.get('seed')}): RMS error "
                     f"{_fmt(v['rms_pct_of_range'])} %, max {_fmt(v['max_pct_of_range'])} % of "
                     "the hinge-moment range (axis 1, axis 2)")
        if "rms_pct_of_range_by_airspeed" in v:
            for V, r, m in zip(v["airspeeds"], v["rms_pct_of_range_by_airspeed"],
                               v["max_pct_of_range_by_airspeed"]):
                lines.append(f"  V = {V:g} m/s: RMS {_fmt(r)} %, max {_fmt(m)} %")
    return lines


def build_command(args) -> int:
    from orchestrator.io.spec import load_cases

    from .build import build

    specs = load_cases(args.spec)
    counts = parse_counts(args.grid)
    if args.workers < 1:
        raise SpecError(f"--workers: must be >= 1, got {args.workers}")
    if not (100 <= args.validation <= 10 ** 6):
        raise SpecError(f"--validation: must be in [100, 1e6] states, got {args.validation}")
    out = args.out_path
    t0 = time.perf_counter()
    s = build(specs, counts=counts, n_validation=args.validation, seed=args.seed,
              workers=args.workers, progress=args.progress)
    s.save(out)
    print(f"{out}: surrogate of {specs[0].name}'s wing (hash {s.wing_hash}), grid "
          f"{'x'.join(map(str, counts))} in (theta1, theta2, phi, chi), "
          f"{s.sampling['states']} panel states, {time.perf_counter() - t0:.1f} s")
    for line in validation_lines(s):
        print(line)
    return 0


def check_command(args) -> int:
    """Read the file, show what it holds, and recheck a sample of its validation states
    against the current panel kernel (and the tables against their stored answers)."""
    from orchestrator.io.safe_yaml import load_yaml_text
    from orchestrator.io.spec import validate_case

    from .build import evaluate_panel
    from .model import load

    path = Path(args.file)
    s = load(path)
    ax = s.grid.axes
    print(f"{path}: foldwing surrogate, wing hash {s.wing_hash}, built from "
          f"{spec_name(s)}")
    print("grid: " + ", ".join(f"{a.name} {a.n} pts [{a.lo:.4g}, {a.hi:.4g}] rad" for a in ax)
          + f"; {s.grid.size} nodes; L = {s.reference_length:.4g} m")
    src = s.panel_options.get("calibration")
    print(f"source: {s.sampling.get('source', '?')}"
          + (f"; calibration {src}" if src else ""))
    for line in validation_lines(s):
        print(line)
    spec = validate_case(load_yaml_text(s.source_spec_yaml, f"{path}: source_spec_yaml"),
                         f"{path}: source_spec_yaml")
    ok = True
    for name, v in s.validation.items():
        st = v["states"]
        if name == "window":  # stored errors are of Q / (rho U^2)
            U2 = st[:, 4] ** 2 + (s.reference_length ** 2) * (st[:, 2:4] ** 2).sum(axis=1)
            norm = (spec.air.density * U2)[:, None]
        else:
            norm = np.ones((len(st), 1))
        rng = np.ptp(v["panel"] / norm, axis=0)
        rng = np.where(rng > 0, rng, 1.0)
        k = np.linspace(0, len(st) - 1, min(len(st), 400)).round().astype(int)
        q, qd, V = st[k, :2], st[k, 2:4], st[k, 4]
        P = evaluate_panel(spec, q, qd, V, calibration=src)
        S = s.moments(q, qd, V, spec.air.density, spec.air.viscosity)
        d_panel = float((np.abs(P - v["panel"][k]) / norm[k] / rng).max())
        d_table = float((np.abs(S - v["surrogate"][k]) / norm[k] / rng).max())
        print(f"recheck {name} ({len(k)} states): current panel vs stored {d_panel:.2g}, "
              f"tables vs stored {d_table:.2g} (max, fraction of the range)")
        if d_panel > 1e-6:
            ok = False
            print(f"  the panel model's answers changed since the build: rebuild {path.name}")
        if d_table > 1e-6:
            ok = False
            print("  the tables do not reproduce their stored validation answers (damaged file)")
    print("check: ok" if ok else "check: FAILED")
    return 0 if ok else 1


def calibrate_command(args) -> int:
    from .calibrate import PARAMS, calibrate, read_cases

    out = args.out_path
    if out.suffix not in (".yaml", ".yml"):
        raise SpecError(f"--out: a .yaml file, got {out.name}")
    holdout = None if args.holdout is None else [h for h in args.holdout.split(",") if h]
    params = PARAMS if args.params is None else tuple(p for p in args.params.split(",") if p)
    counts = parse_counts(args.grid)
    reference = None
    if getattr(args, "benchmarks", None):
        from orchestrator.app.benchmarks import read_reference_classes

        reference = read_reference_classes(Path(args.benchmarks))
    refused: list[str] = []
    cases = read_cases(args.results, reference, refused)
    for line in refused:
        print(line)
    if args.params is None and all(not np.any(c.omega) for c in cases):
        params = tuple(p for p in params if p != "damping_scale")
        print("static poses only (no rates): damping_scale is not identifiable and stays 1")
    cal = calibrate(cases, holdout=holdout, fit_params=params)
    for line in cal.summary_lines():
        print(line)
    spec = next(c.spec for c in cases if c.name in cal.fit_cases)
    if spec.backend.kind != "panel":
        spec = spec.with_backend("panel")
    base_backend = spec.backend.model_dump(mode="json")
    cd90 = cal.params["cd90_scale"] * cal.base_cd90
    needs_surrogate = any(abs(cal.params[p] - v) > 0 for p, v in
                          (("cp_shift", 0.0), ("damping_scale", 1.0)))
    data = spec.model_dump(mode="json")
    if needs_surrogate:
        from .build import build

        h5 = out.with_suffix(".h5")
        s = build([c.spec if c.spec.backend.kind == "panel" else c.spec.with_backend("panel")
                   for c in cases], counts=counts, workers=args.workers,
                  progress=args.progress, calibration=cal.params)
        s.save(h5)
        data["backend"] = {"kind": "surrogate", "file": h5.name,
                           "added_mass": base_backend.get("added_mass", True)}
        print(f"{h5}: surrogate of the calibrated model")
        for line in validation_lines(s):
            print("  " + line)
    else:
        data["backend"] = {**base_backend, "cd90": float(cd90)}
    note = (f"calibrated by foldwing calibrate to {Path(args.results).name} "
            f"({len(cal.fit_cases)} fit cases): "
            + ", ".join(f"{p} = {cal.params[p]:.5g}"
                        + (f" [{cal.interval[p][0]:.5g}, {cal.interval[p][1]:.5g}]"
                           if p in cal.fitted else " (fixed)") for p in PARAMS)
            + f"; C_D90 = {cd90:.5g}")
    data.setdefault("assumptions", {})["backend"] = note[:2000]
    data["name"] = f"{spec.name[:53]}-calibrated"
    data["description"] = (f"{spec.name} with the panel model calibrated to "
                           f"{Path(args.results).name}")[:2000]
    header = ["# Calibrated panel model (foldwing calibrate, "
              f"{time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC).",
              f"# Data: {args.results}; fit cases: {', '.join(cal.fit_cases)}",
              f"# Held-out cases: {', '.join(cal.holdout_cases) or 'none'}"]
    header += ["# " + line for line in cal.summary_lines()]
    header += ["# The case below is the first fit case with the calibrated backend: edit mode,",
               "# airspeed and drive, or use it as the `base` of other case files."]
    text = "\n".join(header) + "\n" + dump_yaml(data)
    _check_spec_text(text, out)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(text)
    tmp.replace(out)
    print(f"written to {out}")
    return 0


def _check_spec_text(text: str, out: Path) -> None:
    """The written spec must validate (it is meant to be run)."""
    from orchestrator.io.spec import validate_case

    d = yaml.safe_load(text)
    b = d.get("backend", {})
    if b.get("kind") == "surrogate":
        d = {**d, "backend": {**b, "file": str(out.parent / b["file"])}}
    validate_case(d, str(out))


def spec_name(s) -> str:
    try:
        return str(yaml.safe_load(s.source_spec_yaml).get("name", "?"))
    except (yaml.YAMLError, AttributeError):
        return "?"
