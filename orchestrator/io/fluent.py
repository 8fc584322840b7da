"""Fluent case generation: journal, motion UDF and cluster scripts from validated case specs.

``generate(cases, out_dir)`` writes, for every case, ``out_dir/<case name>/`` with

* ``run.jou``  -- the TUI journal of a fresh run (mesh, UDF, zone checks, air, model, BCs,
  dynamic mesh, report definitions and file, transient run),
* ``restart.jou`` -- continues from the newest autosave (no compile, no initialization),
* ``smoke.jou`` -- 3 steps on 2 processes with the expected prompts printed (a new release),
* ``motion.c`` -- the UDF: the same 2-DOF dynamics, mode logic and explicit coupling as the
  Python model, constants rendered exactly from the resolved spec,
* ``case.yaml`` -- the resolved spec (``foldwing validate case.yaml`` gives the same case_id),
* ``run.sh``   -- runs Fluent in its own folder: fresh or restart by what is on disk, the
  launch line, transcript scan and a one-line ``status.txt``,

and in ``out_dir`` a ``manifest.csv`` and the SLURM array script ``submit.sh``.

Everything is validated and rendered in memory first, then written into a temporary sibling
folder that is renamed to ``out_dir``: on any error ``out_dir`` is untouched. Scripts locate
folders relative to their own location; the ``--out`` path is never written into a file.
"""

from __future__ import annotations

import csv
import hashlib
import io
from dataclasses import dataclass
from pathlib import Path

import jinja2
import numpy as np

from .. import __version__
from ..cosim import chain_laws
from ..errors import SpecError
from ..physics.dynamics import FullDynamics
from .build import chain_of, dynamics_of, integrator_of, joints_of, time_of
from .csv_columns import column
from .fluent_format import (
    c_array,
    c_double,
    c_int_array,
    integer,
    number,
    safe_file_name,
    safe_name,
    safe_version,
)
from .fluent_releases import (
    RELEASES,
    REPORT_FILE,
    REPORTS,
    command,
    placeholders,
    release_key,
    render_call,
    scheme_string,
)
from .generated import check_cases, check_out_dir, template_environment, write_tree
from .spec import CaseSpec

UDF_LIBRARY = "libudf"
UDF_NAMES = {
    "init": "foldwing_init",
    "step": "foldwing_step",
    "wing_motion": "foldwing_wing_motion",
    "plate_motion": "foldwing_plate_motion",
    "read_state": "foldwing_read_state",
    "write_state": "foldwing_write_state",
    "read_state_hdf": "foldwing_read_state_hdf",
    "write_state_hdf": "foldwing_write_state_hdf",
    "check_case": "foldwing_check_case",
}
JOURNALS = {"run.jou": "transcript.txt", "restart.jou": "transcript-restart.txt",
            "smoke.jou": "transcript-smoke.txt"}
TURBULENCE_TUI = {
    "k-epsilon": ("ke-standard", "standard k-epsilon (the paper's model)"),
    "k-omega-sst": ("kw-sst", "SST k-omega"),
    "laminar": ("laminar", "laminar"),
}
_BATCH_FIELDS = ("partition", "time_limit_hours", "license_name", "nodes", "hpc_license_name",
                 "hpc_licenses", "max_requeue")
MPI = ("intel", "openmpi")


@dataclass(frozen=True)
class _Rendered:
    name: str
    case_id: str
    files: dict[str, str]
    manifest: dict[str, str]


def _vec(v, field: str) -> str:
    return " ".join(number(x, f"{field}[{i}]") for i, x in enumerate(v))


def _positive_int_flag(value, flag: str, hi: int) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool):
        raise SpecError(f"{flag}: must be an integer in [1, {hi}], got {value!r}")
    integer(value, flag, 1, hi)
    return int(value)


MANIFEST_UNITS = {"task": "-", "airspeed": "m/s", "torque_1": "N*m", "torque_2": "N*m"}


def _drive_columns(d) -> tuple[str, str]:
    if d.law == "constant":
        return "constant", number(d.torque, "drive.torque")
    return "dc_motor", number(d.stall_torque, "drive.stall_torque")


def _c_constants(spec: CaseSpec) -> dict[str, str]:
    """The UDF constants, from the same SI objects the Python co-simulation uses."""
    chain = chain_of(spec)
    dyn = dynamics_of(spec, chain)
    integ = integrator_of(spec, dyn)
    j, d = integ.joints, integ.drives
    n_steps = time_of(spec).n_steps
    c = {
        "dt": c_double(spec.time.dt, "time.dt"),
        "n_steps": integer(n_steps, "time.t_end / time.dt", 1, 2_000_000),
        "substeps": integer(spec.time.substeps, "time.substeps", 1, 1000),
        "a2": c_array(chain.a2_b, "joints.axis2.axis"),
        "p2": c_array(chain.P2_b, "joints.axis2.point"),
        "a1p": c_array(chain.a1_p, "joints.axis1.axis"),
        "dp": c_array(chain.d_p, "joints.axis1.point"),
        "r0": c_array(chain.R0.tolist(), "wing.stowed_attitude"),
        "stowed": c_array([j[0].stowed, j[1].stowed], "joints.stowed"),
        "deployed": c_array([j[0].deployed, j[1].deployed], "joints.deployed"),
        "latch": c_int_array([j[0].latch, j[1].latch], "joints.latch"),
        "damping": c_array([j[0].damping, j[1].damping], "joints.damping"),
        "friction": c_array([j[0].friction, j[1].friction], "joints.friction"),
        "friction_speed": c_array([j[0].friction_speed, j[1].friction_speed],
                                  "joints.friction_speed"),
        "drive_law": c_int_array([0 if x.kind == "constant" else 1 for x in d], "drive.law"),
        "drive_torque": c_array([x.torque if x.kind == "constant" else 0.0 for x in d],
                                "drive.torque"),
        "stall_torque": c_array([x.stall_torque if x.kind != "constant" else 0.0 for x in d],
                                "drive.stall_torque"),
        "free_speed": c_array([x.free_speed if x.kind != "constant" else 1.0 for x in d],
                              "drive.free_speed"),
        "case_tag": c_double(float(int(spec.case_id[:13], 16)), "case_id"),
        # the chain step's constants, from the one place the compiled step reads them
        "event_tol": c_double(chain_laws.EVENT_TOL, "EVENT_TOL"),
        "newton": str(int(chain_laws.NEWTON_ITERATIONS)),
        "step_rest": c_double(chain_laws.STEP_REST, "STEP_REST"),
        "diverged": c_double(chain_laws.DIVERGED, "DIVERGED"),
    }
    c.update(_sequence_data(integ))
    if isinstance(dyn, FullDynamics):
        c.update(full="1", m11=c_double(dyn.m11, "dynamics.m11"),
                 m12=c_array(dyn.m12, "dynamics.m12"), m22=c_array(dyn.m22, "dynamics.m22"),
                 v=c_array(dyn.v, "dynamics.v"))
    else:
        c.update(full="0", p_m1=c_double(dyn.M1, "dynamics.M1"),
                 p_h1=c_double(dyn.H1, "dynamics.H1"), p_i1=c_double(dyn.I1, "dynamics.I1"),
                 p_m2=c_double(dyn.M2, "dynamics.M2"), p_h2=c_double(dyn.H2, "dynamics.H2"),
                 p_g=c_double(dyn.g, "dynamics.g"), p_sync=str(int(dyn.synchronous)))
    return c


def _sequence_data(integ) -> dict[str, str]:
    """The mode's sequence as the UDF's stage tables: per stage the driven axes (0/1 flags), the
    trigger's axis (-1: last stage), whether it is the axis's deployed contact, and the angle of
    a travel trigger [rad] (0 when unused)."""
    seq = integ.sequence
    stages = seq.stages
    return {
        "n_stages": str(len(stages)),
        "stage_driven": "{" + ", ".join(c_int_array([int(i in s.driven) for i in (0, 1)],
                                                    f"mode[{k}]")
                                        for k, s in enumerate(stages)) + "}",
        "stage_axis": c_int_array([-1 if s.until is None else s.until.axis for s in stages],
                                  "mode"),
        "stage_latch": c_int_array([int(s.until is not None and s.until.fraction == 1.0)
                                    for s in stages], "mode"),
        "stage_angle": c_array([0.0 if s.until is None or s.until.fraction == 1.0
                                else seq.trigger_angle(k, integ.joints)
                                for k, s in enumerate(stages)], "mode"),
    }


def zone_reference_points(spec: CaseSpec) -> dict[str, np.ndarray]:
    """CG locations of the two dynamic zones at t = 0 (body axes, m): the wing zone turns about
    P1 (on axis 1), the plate zone about P2 (on axis 2). The UDF's rates assume these."""
    chain = chain_of(spec)
    q0 = np.array([j.stowed for j in joints_of(spec)])
    return {"wing": chain.pose(q0).P1_b, "plate": np.array(chain.P2_b, dtype=float)}


def _check_case(spec: CaseSpec) -> None:
    f = spec.fluent
    safe_name(spec.name, "name")
    for field in ("wing_zone", "plate_zone", "inlet_zone", "outlet_zone", "partition",
                  "license_name", "hpc_license_name"):
        safe_name(getattr(f, field), f"fluent.{field}")
    for i, z in enumerate(f.wall_zones):
        safe_name(z, f"fluent.wall_zones[{i}]")
    safe_file_name(f.case_file, "fluent.case_file")
    release_key(f.release)
    if f.mpi not in MPI:
        raise SpecError(f"fluent.mpi: must be one of {sorted(MPI)}, got {f.mpi!r}")
    if f.turbulence_model not in TURBULENCE_TUI:
        raise SpecError(f"fluent.turbulence_model: must be one of {sorted(TURBULENCE_TUI)}, "
                        f"got {f.turbulence_model!r}")
    if spec.coupling.scheme != "explicit":
        raise SpecError("coupling.scheme: the Fluent UDF couples explicitly (moments held over "
                        f"each step); must be 'explicit', got {spec.coupling.scheme!r}")


def _journal_values(spec: CaseSpec, release: str) -> dict[str, str]:
    """Every placeholder of the prompt table, validated and formatted (fluent_format)."""
    f = spec.fluent
    ref = zone_reference_points(spec)
    n_steps = integer(time_of(spec).n_steps, "time.t_end / time.dt", 1, 2_000_000)
    values = {
        "tui_version": RELEASES[release].tui,
        "case_file": f.case_file,
        "restart_case": "restart.cas.h5",
        "write_case": f"{spec.name}-final.cas.h5",
        "udf_library": UDF_LIBRARY,
        **{f"udf_{k}": f"{v}::{UDF_LIBRARY}" for k, v in UDF_NAMES.items()},
        "wing_zone": f.wing_zone, "plate_zone": f.plate_zone,
        "inlet_zone": f.inlet_zone, "outlet_zone": f.outlet_zone,
        "density": number(spec.air.density, "air.density"),
        "viscosity": number(spec.air.viscosity, "air.viscosity"),
        "airspeed": number(spec.airspeed, "airspeed"),
        "remesh_min": number(f.remesh_length_min, "fluent.remesh_length_min"),
        "remesh_max": number(f.remesh_length_max, "fluent.remesh_length_max"),
        "remesh_skew": number(f.remesh_cell_skew_max, "fluent.remesh_cell_skew_max"),
        "dt": number(spec.time.dt, "time.dt"),
        "n_steps": n_steps, "steps": n_steps,
        "iterations": integer(f.iterations_per_step, "fluent.iterations_per_step", 1, 1000),
        "autosave": integer(f.autosave_every, "fluent.autosave_every", 1, 100000),
        "autosave_root": f"{spec.name}-autosave",
    }
    for zone, point in (("wing", "p1"), ("plate", "p2")):
        for c, x in zip("xyz", ref[zone]):
            values[f"{zone}_cg_{c}"] = values[f"{point}_{c}"] = number(
                x, f"{zone} zone CG location {c}")
    return values


def _journal_env(spec: CaseSpec, release: str, transcript: str, smoke: bool) -> dict:
    """The context of one journal template: ``tui(key)`` renders a guarded TUI call."""
    values = {**_journal_values(spec, release), "transcript": transcript}

    def tui(key: str, scheme_args: str = "", lead: bool = True, **override: str) -> str:
        entry = command(key, release)
        missing = placeholders(entry) - values.keys() - override.keys()
        if missing:
            raise KeyError(f"TUI call {key}: no value for {sorted(missing)}")
        prompts = " | ".join(p for p, _ in entry.prompts) or "(no prompts)"
        call = render_call(key, release, {**values, **override}, scheme_args)
        if not lead:
            return call
        if smoke:
            return f"(foldwing-expect {scheme_string(key)} {scheme_string(prompts)})\n{call}"
        return f"; {entry.path}: {prompts}\n{call}"

    exit_entry = command("exit", release)
    return {"tui": tui, "transcript": transcript,
            "exit_text": scheme_string(" ".join([exit_entry.path, *exit_entry.answers]))}


def _render_case(env: jinja2.Environment, spec: CaseSpec, version: str, cores: int) -> _Rendered:
    _check_case(spec)
    f = spec.fluent
    case_id = spec.case_id
    release = release_key(f.release)
    rel = RELEASES[release]
    dt = spec.time.dt
    n_steps = int(round(spec.time.end / dt))
    model_cmd, model_text = TURBULENCE_TUI[f.turbulence_model]
    common = {
        "version": version,
        "case_name": spec.name,
        "case_id": case_id,
        "release": release,
        "tui_version": rel.tui,
        "vcode": rel.code,
        "udf": UDF_NAMES,
        "udf_library": UDF_LIBRARY,
    }
    context = dict(
        **common,
        case_file=f.case_file,
        mode=spec.mode,
        dynamics=spec.dynamics,
        airspeed=number(spec.airspeed, "airspeed"),
        model_cmd=model_cmd,
        model_text=model_text,
        wing_zone=f.wing_zone,
        plate_zone=f.plate_zone,
        inlet_zone=f.inlet_zone,
        outlet_zone=f.outlet_zone,
        wall_zones=list(f.wall_zones),
        dt=number(dt, "time.dt"),
        n_steps=integer(n_steps, "time.t_end / time.dt", 1, 2_000_000),
        t_end=number(n_steps * dt, "time.t_end"),
        iterations=integer(f.iterations_per_step, "fluent.iterations_per_step", 1, 1000),
        autosave_root=f"{spec.name}-autosave",
        report_file=REPORT_FILE,
        reports=[r[0] for r in REPORTS],
    )
    files = {}
    for name, transcript in JOURNALS.items():
        files[name] = env.get_template(f"{name}.j2").render(
            **context, **_journal_env(spec, release, transcript, name == "smoke.jou"))
    files["motion.c"] = env.get_template("motion.c.j2").render(
        **common,
        mode=spec.mode,
        dynamics=spec.dynamics,
        substeps=str(spec.time.substeps),
        dt_text=number(dt, "time.dt"),
        n_steps_text=str(n_steps),
        c=_c_constants(spec),
    )
    files["run.sh"] = env.get_template("run.sh.j2").render(
        **common, case_file=f.case_file, launch=rel.launch, mpi=f.mpi,
        cores=integer(cores, "fluent.cores", 1, 100000), n_steps=context["n_steps"],
        autosave_root=context["autosave_root"], report_file=REPORT_FILE)
    files["case.yaml"] = (f"# Resolved case spec of {spec.name}: foldwing-cosim {version}\n"
                          f"# case_id: {case_id}\n"
                          "# `foldwing validate case.yaml` prints the same case_id.\n"
                          + spec.to_yaml())
    law1, tq1 = _drive_columns(spec.drive.axis1)
    law2, tq2 = _drive_columns(spec.drive.axis2)
    manifest = {"case_name": spec.name, "case_id": case_id, "mode": spec.mode,
                "airspeed": number(spec.airspeed, "airspeed"), "drive_1": law1, "torque_1": tq1,
                "drive_2": law2, "torque_2": tq2, "folder": spec.name,
                "tool_version": version}
    return _Rendered(spec.name, case_id, files, manifest)


def _batch_setting(cases: list[CaseSpec], field: str, override):
    if override is not None:
        return override
    values = {getattr(c.fluent, field) for c in cases}
    if len(values) > 1:
        raise SpecError(f"fluent.{field}: the cases of one batch must agree (one SLURM array), "
                        f"got {sorted(values)}; set it once or pass --{field.split('_')[0]}")
    return values.pop()


def generate(cases: list[CaseSpec], out_dir: Path, *, cores: int | None = None,
             licenses: int | None = None, throttle: int | None = None) -> Path:
    """Write the Fluent case folders of ``cases`` into ``out_dir``; returns the manifest path.

    ``cores``/``licenses``/``throttle`` override the specs' ``fluent`` settings. Raises
    :class:`SpecError` (nothing written) on any invalid name, number or setting.
    """
    cases = check_cases(cases)
    version = safe_version(__version__)
    cores = _positive_int_flag(cores, "--cores", 100000)
    licenses = _positive_int_flag(licenses, "--licenses", 100000)
    throttle = _positive_int_flag(throttle, "--throttle", 10000)
    out = Path(out_dir)
    check_out_dir(out)

    batch_cores = _batch_setting(cases, "cores", cores)
    batch = {
        "cores": integer(batch_cores, "fluent.cores", 1, 100000),
        "licenses": integer(_batch_setting(cases, "licenses", licenses), "fluent.licenses",
                            1, 100000),
        "throttle": integer(_batch_setting(cases, "throttle", throttle), "fluent.throttle",
                            1, 10000),
    }
    for field in _BATCH_FIELDS:
        batch[field] = _batch_setting(cases, field, None)
    safe_name(batch["partition"], "fluent.partition")
    safe_name(batch["license_name"], "fluent.license_name")
    safe_name(batch["hpc_license_name"], "fluent.hpc_license_name")
    hours = integer(batch["time_limit_hours"], "fluent.time_limit_hours", 1, 720)
    nodes = int(integer(batch["nodes"], "fluent.nodes", 1, 1000))
    if batch_cores % nodes:
        raise SpecError(f"fluent.cores: must be a multiple of fluent.nodes ({nodes}): every "
                        f"node runs cores / nodes processes, got {batch_cores}")
    licences = f"{batch['license_name']}:{batch['licenses']}"
    hpc = int(integer(batch["hpc_licenses"], "fluent.hpc_licenses", 0, 100000))
    if hpc:
        licences += f",{batch['hpc_license_name']}:{hpc}"

    env = template_environment()
    rendered = [_render_case(env, c, version, batch_cores) for c in cases]
    batch_id = hashlib.sha256("\n".join(r.case_id for r in rendered).encode()).hexdigest()[:16]
    submit = env.get_template("submit.sh.j2").render(
        version=version, batch_id=batch_id, n_cases=len(rendered),
        last_task=len(rendered) - 1, throttle=batch["throttle"], cores=batch["cores"],
        licences=licences, nodes=nodes, tasks_per_node=batch_cores // nodes,
        max_requeue=integer(batch["max_requeue"], "fluent.max_requeue", 0, 20),
        partition=batch["partition"], hours=hours,
        tasks=[(i, r.name, r.case_id) for i, r in enumerate(rendered)])
    buf = io.StringIO()
    fields = ["task", *rendered[0].manifest]
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([column(k, MANIFEST_UNITS.get(k)) for k in fields])
    for i, r in enumerate(rendered):
        writer.writerow([str(i), *r.manifest.values()])
    manifest = buf.getvalue()

    files = {f"{r.name}/{fname}": text for r in rendered for fname, text in r.files.items()}
    files.update({"manifest.csv": manifest, "submit.sh": submit})
    write_tree(out, files, [f"{r.name}/run.sh" for r in rendered] + ["submit.sh"])
    return out / "manifest.csv"
