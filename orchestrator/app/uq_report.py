"""Report figures of uncertainty and design studies (the ``/uncertainty`` and ``/design``
groups of a results file), each with a caption saying what was uncertain and how many samples.

:func:`uq_figures` draws every figure a file supports and returns ``(path, title, caption)``
per figure; :func:`orchestrator.app.report.build_report` adds them to the report.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from ..io.h5read import Checked, as_str
from ..io.untrusted import output_file
from .uncertainty_io import sobol_warning

#: the outputs whose sensitivity is drawn (tornado and convergence)
TORNADO_OUTPUTS = ("min_torque", "latch_energy_1", "latch_energy_2", "lock_torque_1",
                   "lock_torque_2", "deploy_time")
LABELS = {"min_torque": "minimum torque max(T1, T2) [N*m]", "deploy_time": "deployment time [s]",
          "latch_energy_1": "axis-1 latch energy [J]", "latch_energy_2": "axis-2 latch energy [J]",
          "lock_torque_1": "axis-1 peak lock torque [N*m]",
          "lock_torque_2": "axis-2 peak lock torque [N*m]",
          "drive_torque": "peak drive torque [N*m]"}


STUDY_DPI = 110   # the study figures' resolution
MAX_LABEL = 200       # characters of a label drawn in a figure (an input, a mode, a name)
MAX_NOTE = 2_000      # characters of a design's note (in a caption)
MAX_PATHS = 64        # uncertain inputs


def _plt():
    from .report_figures import pyplot as plt

    return plt()


def _save(fig, path: Path) -> None:
    """Lay out, write at the study figures' resolution and free the figure."""
    from .report_figures import save

    save(fig, path, dpi=STUDY_DPI)


def _what(g: h5py.Group) -> str:
    """'uncertain: a, b, c; N = 8 base samples, 56 per case, Sobol-Saltelli, seed 1'."""
    paths = json.loads(g.attrs["paths"])
    m, n = len(g["unit"]), int(g.attrs["samples"])
    design = (f"Saltelli design on scrambled Sobol points, N = {n} base samples"
              if g.attrs["method"] == "sobol" else f"Latin hypercube, {n} samples")
    return (f"Uncertain: {', '.join(paths)} ({design}; {m} samples per case, seed "
            f"{int(g.attrs['seed'])}; per-sample metric: {g.attrs['metric']}).")


def _bases(g: h5py.Group):
    b = g["bases"][()]
    return [x.decode() for x in b["mode"]], b["airspeed"]


def plot_mode_probability(g: h5py.Group, path: Path) -> tuple:
    plt = _plt()
    mc = g["mode_choice"]
    modes = [m.decode() for m in mc["modes"][()]]
    speeds, P = mc["airspeeds"][()], mc["probability"][()]
    res = float(mc.attrs["resolution"])
    cols = [P[:, j] for j in range(len(modes))] + [mc["tie"][()], mc["none"][()]]
    labels = modes + [f"tie (within {res:g} N*m)", "none deploys"]
    fig, ax = plt.subplots(figsize=(7, 4))
    width = 0.8 / len(cols)
    x = np.arange(len(speeds))
    for j, (y, m) in enumerate(zip(cols, labels)):
        ax.bar(x + (j - (len(cols) - 1) / 2) * width, y, width, label=m)
    ax.set_xticks(x, [f"{v:g}" for v in speeds])
    ax.set_xlabel("airspeed [m/s]")
    ax.set_ylabel("probability of being the best mode")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    _save(fig, path)
    caption = (f"Probability that each mode needs the least {mc.attrs['metric']} at each "
               f"airspeed: the fraction of the samples in which it is the smallest of the "
               f"modes by more than the search's resolution ({res:g}; closer modes are a "
               f"tie), the same samples for every mode. {_what(g)}")
    return path, "Best mode under uncertainty", caption


def plot_distributions(g: h5py.Group, name: str, path: Path) -> tuple:
    plt = _plt()
    modes, speeds = _bases(g)
    values = g["outputs"][name][()]
    fig, ax = plt.subplots(figsize=(8, 4))
    order = sorted(range(len(modes)), key=lambda b: (speeds[b], modes[b]))
    data = [values[b][np.isfinite(values[b])] for b in order]
    ax.boxplot([d if len(d) else [np.nan] for d in data], showfliers=True)
    ax.set_xticks(range(1, len(order) + 1),
                  [f"{modes[b]}\n{speeds[b]:g} m/s" for b in order], fontsize=6, rotation=90)
    ax.set_ylabel(LABELS.get(name, name))
    _save(fig, path)
    missing = int(np.sum(~np.isfinite(values)))
    caption = (f"Distribution of the {LABELS.get(name, name)} per mode and airspeed over the "
               f"samples (box: quartiles, whiskers: 1.5 IQR, points beyond). "
               + (f"{missing} sample cases without a value (not deployed) are left out. "
                  if missing else "") + _what(g))
    return path, f"Distribution: {LABELS.get(name, name)}", caption


def plot_tornado(g: h5py.Group, name: str, path: Path) -> tuple:
    plt = _plt()
    paths = json.loads(g.attrs["paths"])
    h = g["sobol"][name]
    ST, S1 = h["ST"][()], h["S1"][()]
    ok = np.isfinite(ST).all(axis=1)
    mST, mS1 = np.mean(ST[ok], axis=0), np.mean(S1[ok], axis=0)
    conf = np.mean(h["ST_conf"][()][ok], axis=0)
    order = np.argsort(mST)
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(paths) + 1.5))
    y = np.arange(len(paths))
    ax.barh(y, mST[order], xerr=conf[order], color="tab:blue", alpha=0.5, label="total ST")
    ax.barh(y, mS1[order], height=0.4, color="tab:blue", label="first order S1")
    ax.set_yticks(y, [paths[j] for j in order], fontsize=8)
    ax.set_xlabel(f"Sobol index of the {LABELS.get(name, name).split(' [')[0]}")
    ax.legend(fontsize=8)
    warning = sobol_warning(g)
    if warning:
        ax.set_title(f"N = {int(g.attrs['samples'])} base samples: a ranking at most",
                     fontsize=9, color="tab:red")
    _save(fig, path)
    caption = (f"{'Warning: ' + warning + '. ' if warning else ''}"
               f"Sensitivity of the {LABELS.get(name, name)}: first-order (narrow) and total "
               f"(wide, with the mean bootstrap {float(h.attrs['level']):.0%} half-width) Sobol "
               f"indices of each input, averaged over the {int(ok.sum())} of {len(ST)} cases "
               "where the output is defined in every sample (Saltelli 2010 first-order, "
               "Jansen total estimators). An input whose total index is near zero can be fixed "
               f"at any value in its range. {_what(g)}")
    return path, f"Sensitivity: {LABELS.get(name, name)}", caption


def plot_convergence(g: h5py.Group, name: str, path: Path) -> tuple:
    plt = _plt()
    paths = json.loads(g.attrs["paths"])
    c = g["convergence"][name]
    sizes, ST = c["sizes"][()], c["ST"][()]
    fig, ax = plt.subplots(figsize=(6, 4))
    for j, p in enumerate(paths):
        with np.errstate(invalid="ignore"):
            ax.plot(sizes, np.nanmean(ST[:, :, j], axis=1), "o-", label=p)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("base samples N")
    ax.set_ylabel(f"total index, {LABELS.get(name, name)}")
    ax.legend(fontsize=7)
    _save(fig, path)
    warning = sobol_warning(g)
    caption = (f"{'Warning: ' + warning + '. ' if warning else ''}"
               f"Convergence of the total Sobol indices of the {LABELS.get(name, name)} with "
               "the base sample count: each point uses the first N points of the design "
               f"(mean over the cases). Curves that still move at the largest N are not "
               f"converged. {_what(g)}")
    return path, f"Convergence: {LABELS.get(name, name)}", caption


def plot_pareto(h: h5py.Group, name: str, path: Path) -> tuple:
    plt = _plt()
    costs, pareto = h["costs"][()], h["pareto"][()]
    ok = np.isfinite(costs).all(axis=1)
    limits = json.loads(h.attrs["limits"])
    rec = int(h.attrs["recommended"])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    sc = ax.scatter(costs[ok, 0], costs[ok, 1], c=costs[ok, 3], s=12, cmap="viridis",
                    label="deploys by t_max")
    ax.scatter(costs[pareto, 0], costs[pareto, 1], facecolors="none", edgecolors="k", s=40,
               label="Pareto set")
    if rec >= 0:
        ax.scatter([costs[rec, 0]], [costs[rec, 1]], marker="*", s=250, c="red",
                   label="recommended")
    if limits.get("latch_energy") is not None:
        ax.axhline(limits["latch_energy"], color="red", ls="--", lw=1, label="latch limit")
    fig.colorbar(sc, ax=ax, label="deployment time [s]")
    ax.set_xlabel("max drive torque max(T1, T2) [N*m]")
    ax.set_ylabel("larger latch impact energy [J]")
    ax.legend(fontsize=7)
    _save(fig, path)
    n_dep = int(ok.sum())
    caption = (f"Designs of {name} ({h.attrs['mode']}, {float(h.attrs['airspeed']):g} m/s): "
               f"the {n_dep} candidate constant-torque pairs that deploy by t_max, drive torque "
               "against latch energy, coloured by deployment time; circled: the Pareto set over "
               "(drive torque, latch energy, peak lock torque, deployment time); star: the "
               f"recommendation under the limits {json.dumps(limits)}. "
               + (f"{h.attrs['note']}." if h.attrs["note"] else "")
               + " Nominal geometry (no uncertainty).")
    return path, f"Design trade-off: {name}", caption


def _labels(c: Checked, where: str, labels, n: int | None = None) -> list[str]:
    """``labels`` (texts or bytes) as texts of at most MAX_LABEL characters, ``n`` of them."""
    out = [as_str(x) if isinstance(x, bytes) else x for x in labels]
    if not all(isinstance(x, str) and len(x) <= MAX_LABEL for x in out):
        raise c.fail(where, f"must hold texts of at most {MAX_LABEL} characters")
    if n is not None and len(out) != n:
        raise c.fail(where, f"must hold {n} labels, got {len(out)}")
    return out


def check_studies(c: Checked, f: h5py.File) -> None:
    """Check everything :func:`uq_figures` reads of ``/uncertainty`` and ``/design`` (links,
    types, shapes, sizes, JSON, label lengths); a one-line SpecError names the HDF5 path."""
    if "uncertainty" in f:
        g = c.member(f, "uncertainty")
        paths = _labels(c, f"{g.name} attribute 'paths'", c.json(g, "paths", list))
        if not 1 <= len(paths) <= MAX_PATHS:
            raise c.fail(f"{g.name} attribute 'paths'", f"must list 1 to {MAX_PATHS} inputs")
        for key in ("samples", "seed"):
            c.number(g, key)
        for key in ("method", "metric"):
            c.text(g, key, max_len=MAX_LABEL)
        c.dataset(g, "unit", ndim=2)
        bases = c.dataset(g, "bases", ndim=1, numeric=False)
        if bases.dtype.names is None or not {"mode", "airspeed"} <= set(bases.dtype.names) \
                or bases["airspeed"].dtype.kind not in "fi":
            raise c.fail(f"{g.name}/bases", "must be a table with mode and airspeed columns")
        _labels(c, f"{g.name}/bases", list(bases["mode"]))
        mc = c.member(g, "mode_choice")
        c.number(mc, "resolution")
        c.text(mc, "metric", max_len=MAX_LABEL)
        modes = _labels(c, f"{mc.name}/modes", list(c.dataset(mc, "modes", ndim=1,
                                                                numeric=False)))
        speeds = c.array(mc, "airspeeds", (None,))
        c.array(mc, "probability", (len(speeds), len(modes)))
        for key in ("tie", "none"):
            c.array(mc, key, (len(speeds),))
        outputs = c.member(g, "outputs")
        for name in TORNADO_OUTPUTS:
            c.array(outputs, name, (len(bases), None))
        if "sobol" in g:
            sobol, conv = c.member(g, "sobol"), c.member(g, "convergence")
            for name in TORNADO_OUTPUTS:
                h = c.member(sobol, name)
                c.number(h, "level")
                for key in ("S1", "ST", "ST_conf"):
                    c.array(h, key, (None, len(paths)))
                k = c.member(conv, name)
                sizes = c.array(k, "sizes", (None,))
                c.array(k, "ST", (len(sizes), None, len(paths)))
    if "design" in f:
        for name, h in c.members(c.member(f, "design")):
            _labels(c, f"/design/{name[:40]}", [name])
            costs = c.array(h, "costs", (None, 4))
            pareto = c.array(h, "pareto", (len(costs),))
            if pareto.dtype.kind != "b":
                raise c.fail(f"{h.name}/pareto", "must be a boolean mask")
            c.json(h, "limits", dict)
            rec = c.whole(h, "recommended")
            if not -1 <= rec < len(costs):
                raise c.fail(f"{h.name} attribute 'recommended'", f"must be an index in "
                             f"-1..{len(costs) - 1}, got {rec}")
            c.text(h, "mode", max_len=MAX_LABEL)
            c.number(h, "airspeed")
            c.text(h, "note", max_len=MAX_NOTE)


def uq_figures(f: h5py.File, out: Path) -> list[tuple]:
    """Every uncertainty and design figure ``f`` supports, drawn into ``out``."""
    figs = []
    g = f.get("uncertainty")
    if g is not None:
        figs.append(plot_mode_probability(g, out / "uq_mode_probability.png"))
        for name in ("min_torque", "latch_energy_1", "latch_energy_2", "lock_torque_1",
                     "lock_torque_2", "deploy_time"):
            if np.isfinite(g["outputs"][name][()]).any():
                figs.append(plot_distributions(g, name, out / f"uq_dist_{name}.png"))
        for name in TORNADO_OUTPUTS:
            if "sobol" in g and np.isfinite(g["sobol"][name]["ST"][()]).all(axis=1).any():
                figs.append(plot_tornado(g, name, out / f"uq_tornado_{name}.png"))
                figs.append(plot_convergence(g, name, out / f"uq_convergence_{name}.png"))
    for name, h in (f.get("design") or {}).items():
        figs.append(plot_pareto(h, name, output_file(out, "uq_pareto_", name, ".png")))
    return figs
