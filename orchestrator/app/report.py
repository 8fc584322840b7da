"""Reports from a results file: Table 3 (CSV and Markdown), figures (PNG), an offline index.html.

Every number and curve is read from the HDF5 file, so a report shows exactly what is stored.
Paper values (``cases/paper/reference.yaml``) appear beside ours when the file carries them
(``reproduce`` stores the reference in the root attribute ``reference_yaml``).
"""

from __future__ import annotations

import csv
import html
import math
from pathlib import Path

import numpy as np
import yaml

from ..io.csv_columns import column
from ..io.untrusted import output_file
from ..results import Results

MODES = ("synchronous", "nonfixed-first", "fixed-first")
TABLE3_COLUMNS = ["mode", "airspeed", "deploy_time_s", "T1_Nm", "T2_Nm", "T1_down_Nm",
                  "T1_up_Nm", "T2_down_Nm", "T2_up_Nm", "robust_T1_Nm", "robust_T2_Nm",
                  "certified_to_Nm", "resolution_Nm", "paper_deploy_time_s", "paper_T1_Nm",
                  "paper_T2_Nm", "status"]   # keys of a mintorque_rows() row, in CSV order
_UNIT_SUFFIX = {"_s": "s", "_Nm": "N*m"}
CSV_UNITS = {"airspeed": "m/s", "deploy_time_a": "s", "deploy_time_b": "s",
             "deploy_time_diff": "s", "peak_Q1_a": "N*m", "peak_Q1_b": "N*m",
             "peak_Q2_a": "N*m", "peak_Q2_b": "N*m"}   # keys without a unit suffix


def csv_header(key: str) -> str:
    """The CSV header of a row key: ``T1_Nm`` -> ``T1 [N*m]``, ``airspeed`` -> ``airspeed
    [m/s]``, text keys as they are."""
    for suffix, unit in _UNIT_SUFFIX.items():
        if key.endswith(suffix):
            return column(key[:-len(suffix)], unit)
    return column(key, CSV_UNITS.get(key))



def _fmt(x, digits=3, dash=False) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-" if dash else ""
    return f"{x:.{digits}g}"


def reference_rows(r: Results) -> dict[tuple[str, float], dict]:
    text = r.f.attrs.get("reference_yaml")
    if not text:
        return {}
    ref = yaml.safe_load(text)
    return {(row["mode"], float(row["airspeed"])): row for row in ref.get("table3", [])}


def mintorque_rows(r: Results) -> list[dict]:
    """One row per searched case: ours beside the paper's, plus latch impact data."""
    g = r.group("mintorque")
    if g is None:
        return []
    ref = reference_rows(r)
    rows = []
    for name, m in g.items():
        a = m.attrs
        key = (str(a["mode"]), float(a["airspeed"]))
        p = ref.get(key, {})
        best = r.case(a["best_case_id"]) if "best_case_id" in a else None
        ok = math.isfinite(float(a["T_minmax"]))
        pair = a["pair"]
        margins = tuple(float(x) for x in a["margins"]) if "margins" in a and ok \
            else (math.nan,) * 4
        robust = tuple(float(x) for x in a["robust_pair"]) if "robust_pair" in a and ok \
            else (math.nan,) * 2
        rows.append({
            "name": name, "mode": key[0], "airspeed": key[1], "status": str(a["status"]),
            "deploy_time_s": float(a["deploy_time"]) if ok else math.nan,
            "T1_Nm": float(pair[0]) if ok else math.nan,
            "T2_Nm": float(pair[1]) if ok else math.nan,
            "T_max_Nm": float(a["T_minmax"]),
            "T1_down_Nm": margins[0], "T1_up_Nm": margins[1], "T2_down_Nm": margins[2],
            "T2_up_Nm": margins[3], "robust_T1_Nm": robust[0], "robust_T2_Nm": robust[1],
            "certified_to_Nm": float(a.get("certificate_spacing", math.nan)),
            "resolution_Nm": float(a["tol"]),
            "T1_given_T2": float(a["T1_given_T2"]), "T2_given_T1": float(a["T2_given_T1"]),
            "given": tuple(float(x) for x in a["given"]),
            "furthest_deg": tuple(float(x) for x in a["furthest_deg"]),
            "tol": float(a["tol"]),
            "latch_omega": best.latch_omega if best and ok else (math.nan, math.nan),
            "latch_energy": best.latch_energy if best and ok else (math.nan, math.nan),
            "paper_deploy_time_s": _num(p.get("deploy_time")),
            "paper_T1_Nm": _num(p.get("T1")), "paper_T2_Nm": _num(p.get("T2")),
            "paper_note": p.get("note", ""),
        })
    order = {m: i for i, m in enumerate(MODES)}
    return sorted(rows, key=lambda x: (order.get(x["mode"], 9), x["airspeed"]))


def _num(v) -> float:
    return math.nan if v is None else float(v)


def optimal_modes(rows: list[dict]) -> list[dict]:
    """Per airspeed: the mode with the smallest max(T1, T2), ours and the paper's."""
    out = []
    for v in sorted({row["airspeed"] for row in rows}):
        at = [row for row in rows if row["airspeed"] == v]
        ours = [row for row in at if not math.isnan(row["T1_Nm"])]
        paper = [row for row in at if not math.isnan(row["paper_T1_Nm"])]
        best = min(ours, key=lambda x: max(x["T1_Nm"], x["T2_Nm"]), default=None)
        pbest = min(paper, key=lambda x: max(x["paper_T1_Nm"], x["paper_T2_Nm"]), default=None)
        out.append({"airspeed": v, "mode": best["mode"] if best else "none",
                    "T_max": max(best["T1_Nm"], best["T2_Nm"]) if best else math.nan,
                    "paper_mode": pbest["mode"] if pbest else "",
                    "paper_T_max": max(pbest["paper_T1_Nm"], pbest["paper_T2_Nm"])
                    if pbest else math.nan})
    return out


def write_table3(rows: list[dict], out: Path) -> tuple[Path, Path]:
    csv_path, md_path = out / "table3.csv", out / "table3.md"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([csv_header(k) for k in TABLE3_COLUMNS])
        for row in rows:
            w.writerow([row["mode"], f"{row['airspeed']:g}"] +
                       [_fmt(row[k], 6) for k in TABLE3_COLUMNS[2:-1]] + [row["status"]])
    lines = [
        "# Minimum driving torques for deployment within t_max (the paper's Table 3)",
        "",
        "Ours: the pair minimizing max(T1, T2) (the paper's comparison metric), read from the "
        "case's feasibility map (every torque pair in [0, cap]^2 that deploys by t_max, mapped "
        f"adaptively, boundary and minima to {rows[0]['tol'] if rows else 0.1:.3g} N*m), with "
        "the smaller T1 + T2 breaking ties. *certified to h*: every sampled pair below the "
        "reported level fails, on cells of at most h N*m. Margins: how far each torque may "
        "fall (-) and rise (+), the other held, and still deploy (measured by line searches; "
        "'edge' = to 0 or to the cap). Robust: the pair within 10 % of the minimum whose "
        "smallest margin is largest. Latch impact rate and absorbed energy at the minimum. "
        "Paper: Table 3 of Wang et al. (2023). Units: m/s, s, N*m, rad/s, J.",
        "",
        "| mode | V (m/s) | t_d (s) | T1 (N*m) | T2 (N*m) | margins T1 -/+, T2 -/+ (N*m) "
        "| robust T1, T2 (N*m) | paper t_d | paper T1 | paper T2 "
        "| latch rate 1/2 (rad/s) | latch energy 1/2 (J) | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lo, le = row["latch_omega"], row["latch_energy"]
        status = html.escape(row["status"])
        if row["status"].startswith("cannot"):
            status = (f"cannot deploy (furthest {row['furthest_deg'][0]:.0f} / "
                      f"{row['furthest_deg'][1]:.0f} deg)")
        margins = (f"{_fmt(row['T1_down_Nm'])}/{_fmt(row['T1_up_Nm'])}, "
                   f"{_fmt(row['T2_down_Nm'])}/{_fmt(row['T2_up_Nm'])}"
                   if math.isfinite(row["T1_Nm"]) else "")
        robust = (f"{_fmt(row['robust_T1_Nm'])}, {_fmt(row['robust_T2_Nm'])}"
                  if math.isfinite(row["robust_T1_Nm"]) else "")
        lines.append(
            f"| {row['mode']} | {row['airspeed']:g} | {_fmt(row['deploy_time_s'])} | "
            f"{_fmt(row['T1_Nm'])} | {_fmt(row['T2_Nm'])} | {margins} | {robust} | "
            f"{_fmt(row['paper_deploy_time_s'], dash=True)} | "
            f"{_fmt(row['paper_T1_Nm'], dash=True)} | {_fmt(row['paper_T2_Nm'], dash=True)} | "
            f"{_fmt(lo[0])} / {_fmt(lo[1])} | {_fmt(le[0])} / {_fmt(le[1])} | {status} |")
    lines += ["", "## Optimal mode per airspeed (smallest max(T1, T2))", "",
              "| V (m/s) | ours | max T (N*m) | paper | paper max T (N*m) |",
              "|---|---|---|---|---|"]
    for o in optimal_modes(rows):
        lines.append(f"| {o['airspeed']:g} | {o['mode']} | {_fmt(o['T_max'])} | "
                     f"{o['paper_mode']} | {_fmt(o['paper_T_max'])} |")
    notes = [row for row in rows if row["paper_note"]]
    if notes:
        lines += ["", "## Notes on the paper's values", ""]
        lines += [f"- {row['mode']} {row['airspeed']:g} m/s: {row['paper_note']}" for row in notes]
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


# ------------------------------------------------------------------------------------ figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_case(r: Results, case_id: str, path: Path) -> Path:
    """theta, omega, hinge moment and drive torque vs time for one case."""
    plt = _plt()
    c = r.case(case_id)
    t = r.array(case_id, "t")
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    panels = [("theta", "angle (deg)", np.degrees), ("omega", "rate (rad/s)", None),
              ("hinge_moment_aero", "aero hinge moment (N*m)", None),
              ("torque_drive", "drive torque (N*m)", None)]
    for ax, (name, label, conv) in zip(axes.flat, panels):
        y = r.array(case_id, name)
        y = conv(y) if conv else y
        ax.plot(t, y[:, 0], label="axis 1 (non-fixed)")
        ax.plot(t, y[:, 1], label="axis 2 (fixed)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="lower center", ncol=2,
               frameon=False)
    T1, T2 = c.torques
    fig.suptitle(f"{c.name}: {c.mode}, {c.airspeed:g} m/s, T1/T2 = {_fmt(T1)}/{_fmt(T2)} N*m, "
                 f"{c.outcome}" + (f" in {c.deploy_time:.3f} s" if c.outcome.deployed else ""))
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_surface(r: Results, name: str, path: Path, t_max: float = 1.0) -> Path:
    """Deployment time over (T1, T2) on the stored grid: a 3-D surface and filled contours
    (Figs. 12-25). Pairs that do not deploy are a hatched "not deployed" area, never a value;
    the t = t_max line is drawn only where the deployed data cross it."""
    from matplotlib.patches import Patch

    plt = _plt()
    g = r.group("surfaces")[name]
    T1, T2, td = g["T1"][()], g["T2"][()], g["deploy_time"][()]
    X, Y = np.meshgrid(T1, T2, indexing="ij")
    finite = np.isfinite(td)
    tdm = np.ma.masked_invalid(td)
    fig = plt.figure(figsize=(12, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    if finite.any():
        ax3.plot_surface(X, Y, np.where(finite, td, np.nan), cmap="viridis",
                         vmin=np.nanmin(td), vmax=np.nanmax(td))
    ax3.set_xlabel("T1, axis-1 torque (N*m)")
    ax3.set_ylabel("T2, axis-2 torque (N*m)")
    ax3.set_zlabel("deployment time (s)")
    ax3.set_title("deployed pairs only", fontsize=9)
    ax = fig.add_subplot(1, 2, 2)
    handles = []
    if finite.sum() >= 4 and np.ptp(td[finite]) > 0:
        # colour the whole plane from the deployed samples only (nearest deployed value
        # outside them), then cover every not-deployed sample's cell: no time is invented
        from scipy.interpolate import griddata

        filled = np.where(finite, td, griddata((X[finite], Y[finite]), td[finite], (X, Y),
                                               method="nearest"))
        cs = ax.contourf(X, Y, filled, levels=12, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="deployment time (s)")
        if np.nanmin(td) < t_max < np.nanmax(td):
            ax.contour(X, Y, tdm, levels=[t_max], colors="red", linewidths=1.5)
            handles.append(plt.Line2D([], [], color="red", label=f"t = {t_max:g} s"))
    if (~finite).any():
        from matplotlib.patches import Rectangle

        e1, e2 = _cell_edges(T1), _cell_edges(T2)
        for i, j in zip(*np.nonzero(~finite)):
            ax.add_patch(Rectangle((e1[i], e2[j]), e1[i + 1] - e1[i], e2[j + 1] - e2[j],
                                   facecolor="0.85", edgecolor="0.6", hatch="xx", lw=0))
        ax.plot(X[~finite], Y[~finite], "x", color="0.3", ms=4)
        handles.append(Patch(facecolor="0.85", hatch="xx", label="not deployed"))
    ax.set_xlim(T1.min(), T1.max())
    ax.set_ylim(T2.min(), T2.max())
    ax.plot(X[finite], Y[finite], ".", color="k", ms=3)
    handles.append(plt.Line2D([], [], ls="", marker=".", color="k", label="computed pair"))
    ax.set_xlabel("T1, axis-1 torque (N*m)")
    ax.set_ylabel("T2, axis-2 torque (N*m)")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3,
              fontsize=8, frameon=False)
    fig.suptitle(f"{g.attrs['mode']}, {g.attrs['airspeed']:g} m/s: deployment time over "
                 f"{len(T1)} x {len(T2)} torque pairs")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _cell_edges(x: np.ndarray) -> np.ndarray:
    """Edges of the cells around grid points ``x`` (midpoints, clipped to the grid's range)."""
    mid = (x[1:] + x[:-1]) / 2 if len(x) > 1 else np.array([])
    return np.concatenate([[x[0]], mid, [x[-1]]])


def plot_feasibility(r: Results, name: str, path: Path) -> Path:
    """The feasibility map of one case: where each torque pair deploys by t_max (green), fails
    (grey) or fails although a smaller pair deploys (hatched), deployment-time contours, the
    boundary, the minimum with its certificate square, and the most robust pair."""
    from matplotlib.patches import Patch, Rectangle

    from .feasibility_io import HAZARD, read_map

    plt = _plt()
    fm = read_map(r.group("feasibility"), name)
    mt = r.group("mintorque")
    m = mt[name].attrs if mt is not None and name in mt else {}
    cap, reg = fm.cap, fm.region
    fig, ax = plt.subplots(figsize=(7.2, 7.2))
    from matplotlib.colors import ListedColormap

    colours = ("#d4d4d4", "#a8dba0")
    ax.imshow((reg == 1).T.astype(float), origin="lower", extent=(0, cap, 0, cap),
              cmap=ListedColormap(colours), vmin=0, vmax=1, interpolation="nearest",
              aspect="auto")
    t = np.arange(reg.shape[0]) * fm.unit
    if (reg == HAZARD).any():
        ax.contourf(t, t, (reg == HAZARD).T.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=["////"])
    s = fm.samples
    dep = (s[:, 2] > 0.5) & np.isfinite(s[:, 3])
    if dep.sum() >= 6:
        import matplotlib.tri as mtri

        tri = mtri.Triangulation(s[dep, 0], s[dep, 1])
        cx = s[dep, 0][tri.triangles].mean(axis=1)
        cy = s[dep, 1][tri.triangles].mean(axis=1)
        ix = np.clip(np.round(cx / fm.unit).astype(int), 0, reg.shape[0] - 1)
        iy = np.clip(np.round(cy / fm.unit).astype(int), 0, reg.shape[0] - 1)
        tri.set_mask(reg[ix, iy] != 1)
        cs = ax.tricontour(tri, s[dep, 3], levels=8, cmap="viridis", linewidths=0.9)
        ax.clabel(cs, fmt="%.2f s", fontsize=7)
    for line in fm.boundary:
        ax.plot(line[:, 0], line[:, 1], color="k", lw=1.0)
    ax.plot(s[:, 0], s[:, 1], ",", color="0.35", alpha=0.5)
    handles = [Patch(facecolor=colours[1], label="deploys by t_max"),
               Patch(facecolor=colours[0], label="fails"),
               Patch(facecolor="none", hatch="////", label="fails above a deploying pair")]
    if "pair" in m and np.isfinite(m["T_minmax"]):
        T1, T2 = m["pair"]
        level = float(m["T_minmax"])
        ax.add_patch(Rectangle((0, 0), level, level, fill=False, ls="--", color="C3", lw=1))
        handles.append(ax.plot(T1, T2, "*", ms=14, color="C3", mec="k",
                               label=f"min max(T1, T2): ({T1:.2f}, {T2:.2f}) N*m")[0])
        if "robust_pair" in m and np.all(np.isfinite(m["robust_pair"])):
            R1, R2 = m["robust_pair"]
            handles.append(ax.plot(R1, R2, "D", ms=7, color="C0", mec="k",
                                   label=f"most robust within 10 %: ({R1:.2f}, {R2:.2f})")[0])
        handles.append(Rectangle((0, 0), 1, 1, fill=False, ls="--", color="C3",
                                 label="certificate: no sample below deploys"))
    ax.set_xlim(0, cap)
    ax.set_ylim(0, cap)
    ax.set_xlabel("T1, axis-1 drive torque (N*m)")
    ax.set_ylabel("T2, axis-2 drive torque (N*m)")
    ax.set_title(f"{fm.mode}, {fm.airspeed:g} m/s: feasible torques "
                 f"({int(fm.attrs.get('evaluations', len(s)))} runs, "
                 f"resolution {fm.unit:.2g} N*m)", fontsize=10)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2,
              fontsize=7, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_two_modes(r: Results, ids: list[str], path: Path, title: str) -> Path:
    """Angle vs time of several cases (the paper's Fig. 26)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for cid in ids:
        c = r.case(cid)
        t, th = r.array(cid, "t"), np.degrees(r.array(cid, "theta"))
        for i, ls in ((0, "-"), (1, "--")):
            ax.plot(t, th[:, i], ls, label=f"{c.mode}, axis {i + 1}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("deployment angle (deg)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_modes_vs_airspeed(rows: list[dict], path: Path) -> Path | None:
    """max(T1, T2) of the minimum against airspeed per mode, ours and the paper's; only the
    series with data are drawn and labelled. None (no file) when fewer than two airspeeds."""
    if len({row["airspeed"] for row in rows}) < 2:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, mode in enumerate(MODES):
        sel = [row for row in rows if row["mode"] == mode]
        v = [row["airspeed"] for row in sel]
        for keys, style, alpha, who in ((("T1_Nm", "T2_Nm"), "o-", 1.0, "ours"),
                                        (("paper_T1_Nm", "paper_T2_Nm"), "s:", 0.6, "paper")):
            y = [max(row[keys[0]], row[keys[1]]) for row in sel]
            if any(math.isfinite(x) for x in y):
                ax.plot(v, y, style, color=f"C{i}", alpha=alpha, label=f"{mode} ({who})")
    ax.set_xlabel("airspeed (m/s)")
    ax.set_ylabel("max(T1, T2) to deploy within t_max (N*m)")
    ax.set_title("Optimal mode: lowest curve at each airspeed")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------ report
def compare_rows(a: Results, b: Results) -> list[dict]:
    """Cases of the same name in both files: deployment times and peak hinge moments."""
    b_by_name = {c.name: c for c in b.cases(status="complete")}
    rows = []
    for ca in a.cases(status="complete"):
        cb = b_by_name.get(ca.name)
        if cb is None:
            continue
        pa = np.nanmax(np.abs(a.array(ca.case_id, "hinge_moment_aero")), axis=0)
        pb = np.nanmax(np.abs(b.array(cb.case_id, "hinge_moment_aero")), axis=0)
        rows.append({"name": ca.name, "mode": ca.mode, "airspeed": ca.airspeed,
                     "source_a": ca.source, "source_b": cb.source,
                     "deploy_time_a": ca.deploy_time, "deploy_time_b": cb.deploy_time,
                     "deploy_time_diff": cb.deploy_time - ca.deploy_time,
                     "peak_Q1_a": pa[0], "peak_Q1_b": pb[0], "peak_Q2_a": pa[1],
                     "peak_Q2_b": pb[1], "ids": (ca.case_id, cb.case_id)})
    return rows


def write_compare(a: Results, b: Results, rows: list[dict], out: Path) -> list[Path]:
    files = []
    cols = ["name", "mode", "airspeed", "source_a", "source_b", "deploy_time_a",
            "deploy_time_b", "deploy_time_diff", "peak_Q1_a", "peak_Q1_b", "peak_Q2_a",
            "peak_Q2_b"]
    path = out / "compare.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([csv_header(c) for c in cols])
        for row in rows:
            w.writerow([row[c] if isinstance(row[c], str) else _fmt(row[c], 6) for c in cols])
    files.append(path)
    md = ["# Comparison", "", f"A = {a.path.name}, B = {b.path.name}", "",
          "| case | t_d A (s) | t_d B (s) | B - A (s) | peak Q1 A/B (N*m) | peak Q2 A/B (N*m) |",
          "|---|---|---|---|---|---|"]
    plt = _plt()
    for row in rows:
        md.append(f"| {row['name']} | {_fmt(row['deploy_time_a'])} | "
                  f"{_fmt(row['deploy_time_b'])} | {_fmt(row['deploy_time_diff'])} | "
                  f"{_fmt(row['peak_Q1_a'])} / {_fmt(row['peak_Q1_b'])} | "
                  f"{_fmt(row['peak_Q2_a'])} / {_fmt(row['peak_Q2_b'])} |")
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for res, cid, ls in ((a, row["ids"][0], "-"), (b, row["ids"][1], "--")):
            t = res.array(cid, "t")
            for ax, name, conv in ((axes[0], "theta", np.degrees),
                                   (axes[1], "hinge_moment_aero", None)):
                y = res.array(cid, name)
                y = conv(y) if conv else y
                for i in (0, 1):
                    ax.plot(t, y[:, i], ls, color=f"C{i}",
                            label=f"{res.path.name} axis {i + 1}")
        axes[0].set_ylabel("angle (deg)")
        axes[1].set_ylabel("aero hinge moment (N*m)")
        for ax in axes:
            ax.set_xlabel("time (s)")
            ax.grid(alpha=0.3)
        fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=7,
                   frameon=False)
        fig.suptitle(f"{row['name']}: {row['mode']}, {row['airspeed']:g} m/s (solid A, dashed B)")
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        png = output_file(out, "compare_", row["name"], ".png")
        fig.savefig(png, dpi=90)
        plt.close(fig)
        files.append(png)
    md_path = out / "compare.md"
    md_path.write_text("\n".join(md) + "\n")
    return [md_path] + files


def build_report(results_path: Path, out: Path, compare: str | Path | None = None
                 ) -> list[Path]:
    """Write every table and figure of ``results_path`` into ``out``; returns the files.
    With ``compare``, also overlay the cases of the same name from a second file."""
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    with Results(results_path) as r:
        crows, cnames = None, None
        if compare is not None:
            with Results(compare) as b:
                crows, cnames = compare_rows(r, b), (r.path.name, b.path.name)
                files += write_compare(r, b, crows, out)
        rows = mintorque_rows(r)
        if rows:
            files += write_table3(rows, out)
            chart = plot_modes_vs_airspeed(rows, out / "modes_vs_airspeed.png")
            if chart is not None:
                files.append(chart)
        maps = r.group("feasibility")
        for name in sorted(maps or []):
            files.append(plot_feasibility(r, name, out / f"map_{name}.png"))
        surfaces = r.group("surfaces")
        for name in sorted(surfaces or []):
            files.append(plot_surface(r, name, output_file(out, "surface_", name, ".png")))
        cases = r.cases(status="complete")
        for c in cases if "uncertainty" not in r.f else ():  # a study: hundreds of samples
            files.append(plot_case(r, c.case_id, output_file(out, "case_", c.name, ".png")))
        by_mode = {}
        for c in cases:
            by_mode.setdefault(c.airspeed, {}).setdefault(c.mode, c.case_id)
        if 40.0 in by_mode and {"synchronous", "nonfixed-first"} <= set(by_mode[40.0]):
            ids = [by_mode[40.0]["synchronous"], by_mode[40.0]["nonfixed-first"]]
            files.append(plot_two_modes(r, ids, out / "fig26_modes_40.png",
                                        "Deployment angles at 40 m/s (cf. the paper's Fig. 26)"))
        extra = _uq_figures(r, out)
        files += [fig[0] for fig in extra]
        files.append(write_index(out, files, r, rows=rows, compare=crows,
                                 compare_names=cnames, extra=extra))
    return files


def _uq_figures(r: Results, out: Path) -> list[tuple]:
    """The uncertainty and design figures (:mod:`orchestrator.app.uq_report`); a malformed
    group is refused naming it."""
    from ..errors import SpecError
    from .uq_report import uq_figures

    try:
        return uq_figures(r.f, out)
    except (KeyError, ValueError, TypeError, IndexError, AttributeError) as exc:
        raise SpecError(f"{r.path}: /uncertainty or /design: not a study written by foldwing "
                        f"({type(exc).__name__}: {str(exc)[:120]})") from None


def write_index(out: Path, files: list[Path], r: Results, *, rows: list[dict] | None = None,
                compare: list[dict] | None = None, compare_names: tuple[str, str] | None = None,
                extra: list[tuple] = ()) -> Path:
    """A single offline page (``templates/report.html.j2``): provenance, Table 3, notes, every
    figure with its caption and the data files, relative links only."""
    from .report_html import render_index

    rows = mintorque_rows(r) if rows is None else rows
    return render_index(out, files, r, rows=rows, optimal=optimal_modes(rows), compare=compare,
                        compare_names=compare_names, extra=extra)
