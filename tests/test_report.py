"""Reports: every listed file exists, links resolve, the numbers come from the HDF5 file."""

from __future__ import annotations

import html
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import h5py
import numpy as np
import pytest

from orchestrator.app.report import (
    TABLE3_COLUMNS,
    build_report,
    csv_header,
    plot_modes_vs_airspeed,
)
from orchestrator.errors import SpecError
from orchestrator.results import open_results

from .conftest import PAPER_DIR, read_csv_with_units


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    """mintorque over two vacuum cases, with the paper's reference attached."""
    from orchestrator.app.execution import SerialExecutor
    from orchestrator.app.mintorque import search_task, write_result
    from orchestrator.app.surfaces import surface_task, write_surface
    from orchestrator.io.hdf5 import atomic_h5, write_summary
    from orchestrator.io.spec import load_cases

    d = tmp_path_factory.mktemp("study")
    cases = [c.with_backend("vacuum") for c in load_cases(PAPER_DIR / "study.yaml")
             if c.airspeed == 40.0 and c.mode != "fixed-first"]
    ex = SerialExecutor()
    path = d / "study.h5"
    with atomic_h5(path) as f:
        f.attrs["reference_yaml"] = (PAPER_DIR / "reference.yaml").read_text()
        for c in cases:
            write_result(f, c, ex.submit(search_task, c.canonical_json(), 40.0, 0.5, 5, 10.0)
                         .result())
            _, T1, T2, td = surface_task(c.canonical_json(), [5.0, 15.0, 30.0], [5.0, 15.0], 1.5)
            write_surface(f, c, T1, T2, td)
        write_summary(f)
    return path


@pytest.mark.slow
def test_report_files_links_and_data(small_study, tmp_path):
    out = tmp_path / "rep"
    files = build_report(small_study, out)
    names = {f.name for f in files}
    assert {"table3.csv", "table3.md", "index.html", "fig26_modes_40.png"} <= names
    assert "modes_vs_airspeed.png" not in names  # one airspeed: no chart of single points
    assert any(n.startswith("surface_") for n in names)
    assert any(n.startswith("case_") for n in names)
    for f in files:
        assert f.exists() and f.stat().st_size > 0
        if f.suffix == ".png":
            assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = (out / "index.html").read_text()
    for ref in re.findall(r'src="([^"]+)"', page):
        assert (out / ref).exists(), ref
    rows = read_csv_with_units(out / "table3.csv")
    assert list(rows[0]) == [csv_header(k) for k in TABLE3_COLUMNS] and len(rows) == 2
    assert list(rows[0])[:4] == ["mode", "airspeed [m/s]", "deploy_time [s]", "T1 [N*m]"]
    sync = next(r for r in rows if r["mode"] == "synchronous")
    assert float(sync["paper_T1 [N*m]"]) == 18 and float(sync["paper_deploy_time [s]"]) == 0.63
    with h5py.File(small_study, "r") as f:
        stored = f["mintorque"]["paper-synchronous-v40"].attrs["pair"]
    assert float(sync["T1 [N*m]"]) == pytest.approx(stored[0], rel=1e-5)


@pytest.mark.slow
def test_changing_a_stored_value_changes_the_table(small_study, tmp_path):
    with h5py.File(small_study, "a") as f:
        m = f["mintorque"]["paper-synchronous-v40"]
        old = m.attrs["pair"].copy()
        m.attrs["pair"] = np.array([123.456, old[1]])
    try:
        build_report(small_study, tmp_path)
        rows = read_csv_with_units(tmp_path / "table3.csv")
        sync = next(r for r in rows if r["mode"] == "synchronous")
        assert float(sync["T1 [N*m]"]) == pytest.approx(123.456)
        assert "123" in (tmp_path / "table3.md").read_text()
    finally:
        with h5py.File(small_study, "a") as f:
            f["mintorque"]["paper-synchronous-v40"].attrs["pair"] = old


@pytest.mark.slow
def test_compare_overlays_same_cases(small_study, tmp_path):
    files = build_report(small_study, tmp_path, compare=small_study)
    assert (tmp_path / "compare.csv").exists()
    rows = read_csv_with_units(tmp_path / "compare.csv")
    assert len(rows) == 2 and all(float(r["deploy_time_diff [s]"]) == 0.0 for r in rows)
    assert {"peak_Q1_a [N*m]", "airspeed [m/s]", "name", "source_b"} <= set(rows[0])
    assert any(f.name.startswith("compare_") and f.suffix == ".png" for f in files)


def test_other_schema_version_refused(tmp_path):
    p = tmp_path / "old.h5"
    with h5py.File(p, "w") as f:
        f.attrs["schema_name"] = "foldwing-results"
        f.attrs["schema_version"] = "0.3"
    with pytest.raises(SpecError, match=r"schema version 0\.3 .*\(reads 1\.x, 2\.x; writes 2\.0\)"):
        open_results(p)
    (tmp_path / "junk.h5").write_bytes(b"not hdf5 at all")
    with pytest.raises(SpecError, match="not a readable HDF5 file"):
        open_results(tmp_path / "junk.h5")


def test_results_api_filters_and_units(small_study):
    with open_results(small_study) as r:
        sync = r.cases(mode="synchronous")
        assert len(sync) == 1 and sync[0].airspeed == 40.0
        th = r.array(sync[0].case_id, "theta")
        assert th.units == "rad" and th.shape[1] == 2
        assert r.cases(airspeed=10.0) == []


class _Page(HTMLParser):
    """Collects links, images, ids, figures with their captions and the table headers."""

    def __init__(self):
        super().__init__()
        self.links, self.images, self.ids, self.figures = [], [], set(), []
        self.th: dict[str, list[str]] = {}
        self._section, self._fig, self._cap, self._th = None, None, False, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "section":
            self._section = a.get("id")
        elif tag == "a" and "href" in a:
            self.links.append(a["href"])
        elif tag == "figure":
            self._fig = {"img": None, "caption": ""}
        elif tag == "img":
            self.images.append(a["src"])
            if self._fig is not None:
                self._fig["img"] = a["src"]
        elif tag == "figcaption":
            self._cap = True
        elif tag == "th":
            self._th = ""

    def handle_endtag(self, tag):
        if tag == "figure":
            self.figures.append(self._fig)
            self._fig = None
        elif tag == "figcaption":
            self._cap = False
        elif tag == "th":
            self.th.setdefault(self._section, []).append(self._th)
            self._th = None

    def handle_data(self, data):
        if self._cap and self._fig is not None:
            self._fig["caption"] += data
        if self._th is not None:
            self._th += data


def _parse(page: str) -> _Page:
    p = _Page()
    p.feed(page)
    p.close()
    return p


@pytest.mark.slow
def test_index_html_links_figures_captions_and_table(small_study, tmp_path):
    out = tmp_path / "rep"
    (out / "fluent" / "synchronous_40").mkdir(parents=True)  # as reproduce writes them
    files = build_report(small_study, out, compare=small_study)
    p = _parse((out / "index.html").read_text(encoding="utf-8"))
    assert "fluent/synchronous_40/" in p.links and "fluent" in {Path(h).name for h in p.links}
    pngs = sorted(f.name for f in files if f.suffix == ".png")
    assert sorted(p.images) == pngs and len(pngs) >= 6
    for src in p.images:
        assert (out / src).is_file(), src
    for href in p.links:
        if href.startswith("#"):
            assert href[1:] in p.ids, href
        else:
            assert (out / href).exists(), href
    targets = {Path(h).name for h in p.links}
    assert {small_study.name, "table3.csv", "table3.md", "compare.csv"} <= targets
    assert len(p.figures) == len(p.images)
    for fig in p.figures:
        assert fig["img"] and len(fig["caption"].split()) >= 12, fig
    maps = [f for f in p.figures if f["img"].startswith("map_")]
    assert len(maps) == 2
    for fig in maps:
        assert "hatched" in fig["caption"] and "star" in fig["caption"] and "N·m" in fig["caption"]
    heads = p.th["table3"]
    assert heads[0] == "mode" and heads[-1] == "status"
    for unit in ("(m/s)", "(s)", "(N·m)", "(rad/s)", "(J)"):
        assert any(h.endswith(unit) for h in heads), unit
    assert any(h.startswith("paper T1") for h in heads)
    assert "(m/s)" in "".join(p.th["compare"])
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "foldwing-cosim" in page and "<details>" in page and "paper-synchronous-v40" in page


@pytest.mark.slow
def test_index_html_escapes_stored_text(small_study, tmp_path):
    copy = tmp_path / "evil.h5"
    shutil.copy(small_study, copy)
    with h5py.File(copy, "a") as f:
        ref = f.attrs["reference_yaml"].replace(
            "lower torques did not deploy at all (text)", "<script>alert(1)</script> & co")
        assert ref != f.attrs["reference_yaml"]
        f.attrs["reference_yaml"] = ref
        f.attrs["study"] = "<img src=x onerror=alert(2)>"
    build_report(copy, tmp_path / "rep")
    page = (tmp_path / "rep" / "index.html").read_text(encoding="utf-8")
    assert "<script>" not in page and "<img src=x" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in page
    assert "&lt;img src=x onerror=alert(2)&gt;" in page


def test_modes_chart_needs_two_airspeeds_and_labels_only_drawn_series(tmp_path, monkeypatch):
    nan = float("nan")

    def row(mode, v, t1, p1):
        return {"mode": mode, "airspeed": v, "T1_Nm": t1, "T2_Nm": 0.0, "paper_T1_Nm": p1,
                "paper_T2_Nm": p1}

    assert plot_modes_vs_airspeed([row("synchronous", 40.0, 10.0, 18.0)],
                                  tmp_path / "one.png") is None
    assert not (tmp_path / "one.png").exists()
    import matplotlib.axes

    labels = []
    legend = matplotlib.axes.Axes.legend

    def spy(self, *a, **k):
        labels.extend(self.get_legend_handles_labels()[1])
        return legend(self, *a, **k)

    monkeypatch.setattr(matplotlib.axes.Axes, "legend", spy)
    rows = [row("synchronous", 10.0, 16.0, 14.0), row("synchronous", 40.0, 10.0, 18.0),
            row("fixed-first", 10.0, 24.0, nan), row("fixed-first", 40.0, 60.0, nan)]
    assert plot_modes_vs_airspeed(rows, tmp_path / "two.png").exists()
    assert labels == ["synchronous (ours)", "synchronous (paper)", "fixed-first (ours)"]


def test_surface_never_colours_undeployed_pairs_with_a_time(tmp_path, monkeypatch):
    """The contour data hold only stored times; the undeployed cells are hatched patches."""
    import matplotlib.axes
    import matplotlib.patches

    from orchestrator.app.report import plot_surface

    T1, T2 = np.array([0.0, 10.0, 20.0, 30.0]), np.array([0.0, 10.0, 20.0])
    td = np.array([[np.nan, np.nan, np.nan], [np.nan, 1.4, np.nan],
                   [0.9, 0.7, 0.6], [0.5, 0.45, 0.4]])
    with h5py.File(tmp_path / "s.h5", "w") as f:
        g = f.create_group("surfaces/x")
        g["T1"], g["T2"], g["deploy_time"] = T1, T2, td
        g.attrs["mode"], g.attrs["airspeed"] = "synchronous", 40.0
        seen, patches = [], []
        contourf, add_patch = matplotlib.axes.Axes.contourf, matplotlib.axes.Axes.add_patch

        def spy(self, X, Y, Z, *a, **k):
            seen.append(np.asarray(Z, dtype=float))
            return contourf(self, X, Y, Z, *a, **k)

        def spy_patch(self, p):
            if isinstance(p, matplotlib.patches.Rectangle) and p.get_hatch():
                patches.append(p)
            return add_patch(self, p)

        monkeypatch.setattr(matplotlib.axes.Axes, "contourf", spy)
        monkeypatch.setattr(matplotlib.axes.Axes, "add_patch", spy_patch)

        class R:
            def group(self, name):
                return f[name]

        plot_surface(R(), "x", tmp_path / "s.png", t_max=1.0)
    assert (tmp_path / "s.png").exists() and seen
    assert set(np.unique(seen[0])) <= set(td[np.isfinite(td)])  # stored times only
    assert len(patches) == int(np.isnan(td).sum())


@pytest.mark.slow
def test_index_html_opens_with_the_answer_and_the_model_that_gave_it(small_study, tmp_path):
    """The summary block comes first (before Table 3): the model (here the vacuum backend,
    said to be verification only, so no CFD-trust paragraph), the least-torque mode per
    airspeed with its pair."""
    out = tmp_path / "rep"
    build_report(small_study, out)
    page = (out / "index.html").read_text(encoding="utf-8")
    assert page.index('<section id="summary">') < page.index('<section id="table3">')
    summary = page[page.index('<section id="summary">'):]
    summary = summary[:summary.index("</section>")]
    assert "<b>Model:</b> no aerodynamic loads (vacuum backend: verification only)." in summary
    (line,) = re.findall(r"<li>(40 m/s: [^<]*)</li>", summary)
    assert re.match(r"40 m/s: (synchronous|nonfixed-first), \(T1, T2\) = \([\d.]+, [\d.]+\) "
                    r"N\*m", line), line
    assert "How far to trust" not in summary


def test_the_answer_names_the_panel_law_flags_knife_edges_and_says_how_far_to_trust():
    from orchestrator.app.report_summary import PANEL_TRUST, answer

    def row(mode, T1_up, T2_up):
        return {"mode": mode, "airspeed": 40.0, "T1_Nm": 10.4, "T2_Nm": 0.0,
                "T1_up_Nm": T1_up, "T2_up_Nm": T2_up, "resolution_Nm": 0.1,
                "robust_T1_Nm": 11.0, "robust_T2_Nm": 1.0}

    rows = [row("synchronous", 5.0, 0.2), row("nonfixed-first", 5.0, 1.0)]
    optimal = [{"airspeed": 40.0, "mode": "synchronous", "T_max": 10.4,
                "paper_mode": "nonfixed-first", "paper_T_max": 15.0}]
    a = answer([{"backend": {"kind": "panel", "separated": "planform"}}], {"foldwing"}, rows,
               optimal)
    assert a.model.startswith("the built-in quasi-steady panel model") and \
        a.model.endswith("separated-flow law planform")
    assert a.lines == ["40 m/s: synchronous, (T1, T2) = (10.4, 0) N*m; robust pair (11, 1) N*m "
                       "(the paper: nonfixed-first, 15 N*m)"]
    assert a.flags == ["synchronous 40 m/s: knife edge, use the robust pair"]
    assert a.trust == PANEL_TRUST["planform"] and "within 3 % of measured AR 0.5" in a.trust
    old = answer([{"backend": {"kind": "panel"}}], {"foldwing"}, rows, optimal)
    assert old.model.endswith("separated-flow law independence")   # written before the field
    assert old.trust == PANEL_TRUST["independence"] and "half the measured" in old.trust
    assert answer([{}], {"fluent"}, [], []).model.endswith("; Fluent histories (ingested)")


@pytest.mark.slow
def test_figures_are_numbered_in_page_order_with_the_modes_chart_first(tmp_path):
    """Two airspeeds: the modes-against-airspeed chart is Figure 1, its section the first of
    the figures, and the numbers run 1, 2, ... down the page."""
    from orchestrator.app.execution import SerialExecutor
    from orchestrator.app.mintorque import search_task, write_result
    from orchestrator.io.hdf5 import atomic_h5, write_summary
    from orchestrator.io.spec import load_cases

    cases = [c.with_backend("vacuum") for c in load_cases(PAPER_DIR / "study.yaml")
             if c.airspeed in (30.0, 40.0) and c.mode != "fixed-first"]
    path = tmp_path / "two.h5"
    with atomic_h5(path) as f:
        f.attrs["reference_yaml"] = (PAPER_DIR / "reference.yaml").read_text()
        for c in cases:
            write_result(f, c, SerialExecutor().submit(search_task, c.canonical_json(), 40.0,
                                                       0.5, 5, 10.0).result())
        write_summary(f)
    build_report(path, tmp_path / "rep")
    page = (tmp_path / "rep" / "index.html").read_text(encoding="utf-8")
    numbers = [int(n) for n in re.findall(r"<b>Figure (\d+)\. ", page)]
    assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) >= 5
    assert re.search(r"<b>Figure 1\. Minimum torque per mode against airspeed</b>", page)
    sections = re.findall(r'<section id="(\w+)"', page)
    assert sections.index("modes") < sections.index("maps")


def test_a_panel_report_states_the_laws_errors_from_the_committed_data(tmp_path):
    """A report of panel-model runs carries the separated-flow laws' error tables, cell for cell
    those of docs/aero-validation.md (one function over validation/); a vacuum-only report
    does not."""
    from orchestrator.app.separated_laws import error_tables
    from orchestrator.cli import main

    run = tmp_path / "run.h5"
    assert main(["-qq", "run", str(PAPER_DIR / "nonfixed_first_40.yaml"), "--out", str(run)]) == 0
    build_report(run, tmp_path / "rep")
    page = (tmp_path / "rep" / "index.html").read_text(encoding="utf-8")
    p = _parse(page)
    tables = error_tables()
    assert p.th["laws"] == [h for header, _ in tables for h in header]
    for _, rows in tables:
        for row in rows:
            assert "".join(f"<td>{cell}</td>" for cell in row) in page, row
    assert 'href="#laws"' in page
    build_report(_vacuum_run(tmp_path), tmp_path / "rep2")
    assert 'id="laws"' not in (tmp_path / "rep2" / "index.html").read_text(encoding="utf-8")


def _vacuum_run(tmp_path: Path) -> Path:
    from orchestrator.cli import main

    path = tmp_path / "vacuum.h5"
    assert main(["-qq", "run", str(PAPER_DIR / "nonfixed_first_40.yaml"), "--out", str(path),
                 "--backend", "vacuum"]) == 0
    return path


def test_table3_status_cells_are_short_flags_with_the_whole_status_below():
    """Each status cell of the report's Table 3 is at most 80 characters (flags: knife edge,
    more torque fails, F split, the certificate); the full status of every row is in the
    collapsed block after the table."""
    from orchestrator.app.report_summary import STATUS_FLAG_MAX, status_flag

    long = ("non-monotone: more torque fails: (17.5, 3.12) deploys, (17.5, 3.2) does not (351 "
            "N*m^2 of the map fails above a deploying pair); the minimum fails if a torque "
            "rises: margins T1 -0/+83.6(edge), T2 -0(edge)/+0 N*m; F has 2 separate regions; "
            "minimum certified to 2.5 N*m (53 samples below, none deploys)")
    row = {"status": long, "T1_up_Nm": 83.6, "T2_up_Nm": 0.0, "resolution_Nm": 0.078,
           "certified_to_Nm": 2.5}
    flag = status_flag(row)
    assert flag == "knife edge: use robust pair; more torque fails; F split; certified " \
                   "to 2.5 N*m"
    assert len(flag) <= STATUS_FLAG_MAX == 80
    ok = dict(row, status="ok (certified to 1.25 N*m (9 samples below, none deploys))",
              T2_up_Nm=20.0, certified_to_Nm=1.25)
    assert status_flag(ok) == "certified to 1.25 N*m"
    assert status_flag(dict(row, status="cannot deploy: no pair up to 100 N*m deploys by "
                                        "t_max = 1 s")) == "cannot deploy within the cap"


def test_report_table3_status_column_has_no_cell_over_80_characters(small_study, tmp_path):
    out = tmp_path / "rep"
    build_report(small_study, out)
    page = (out / "index.html").read_text(encoding="utf-8")
    table = page[page.index('<section id="table3">'):]
    table = table[:table.index("</section>")]
    heads = re.findall(r'<th scope="col">([^<]*)', table)
    assert heads[-1] == "status"
    rows = re.findall(r"<tr>(<td>.*?)</tr>", table, flags=re.S)
    assert rows
    for r in rows:
        cells = re.findall(r"<td>(.*?)</td>", r, flags=re.S)
        assert len(cells) == len(heads) and len(html.unescape(cells[-1])) <= 80, cells[-1]
    details = table[table.index('<details id="status-details">'):]
    assert details.count("<li>") == len(rows)


@pytest.mark.slow
def test_figures_drawn_in_worker_processes_equal_those_drawn_here(small_study, tmp_path):
    serial = build_report(small_study, tmp_path / "one", workers=1)
    parallel = build_report(small_study, tmp_path / "two", workers=2)
    assert [f.name for f in serial] == [f.name for f in parallel]
    assert sum(f.suffix == ".png" for f in serial) >= 4
    stamp = re.compile(rb"\d{4}-\d\d-\d\d \d\d:\d\d UTC")   # when the page was made
    for a, b in zip(serial, parallel):
        assert stamp.sub(b"", a.read_bytes()) == stamp.sub(b"", b.read_bytes()), a.name


@pytest.mark.slow
def test_a_figure_that_fails_in_a_worker_fails_the_report_and_writes_no_page(
        small_study, tmp_path, monkeypatch):
    from orchestrator.app import report

    def broken(r, case_id, path):
        raise SpecError(f"{case_id}: cannot be drawn (test)")

    monkeypatch.setitem(report._FIGURES, "case", broken)   # forked workers inherit it
    with pytest.raises(SpecError, match="cannot be drawn"):
        build_report(small_study, tmp_path / "rep", workers=2)
    assert not (tmp_path / "rep" / "index.html").exists()
