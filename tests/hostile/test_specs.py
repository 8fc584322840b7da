"""Hostile specs: every one refused with exit 2, one-line errors naming the field and the bound,
no traceback, nothing written, in under a second (large inputs are generated here)."""

from __future__ import annotations

import os

import pytest

from .helpers import PAPER_WING, assert_refused

HEAD = "base: paper_wing.yaml\nname: ok\n"
DRIVE = "drive: {axis1: {law: constant, torque: 1}, axis2: {law: constant, torque: 1}}\n"

# id -> (spec text after HEAD, message fragment)
SPECS = {
    # duplicate keys, with both lines
    "dup-top": ("airspeed: 10\nairspeed: 20\n",
                "line 4: duplicate key 'airspeed' (first at line 3)"),
    "dup-nested": ("drive:\n  axis1: {law: constant, torque: 1}\n  axis1: {law: constant, "
                   "torque: 2}\n", "duplicate key 'axis1' (first at line 4)"),
    "dup-name": ("name: other\n", "line 3: duplicate key 'name' (first at line 2)"),
    "dup-flow": ("air: {density: 1.2, density: 1.3}\n", "duplicate key 'density'"),
    # strict types
    "yes-number": ("airspeed: yes\n", "airspeed: must be a number, got 'yes'"),
    "on-number": ("airspeed: on\n", "airspeed: must be a number, got 'on'"),
    "true-number": ("airspeed: true\n", "airspeed: must be a number, got true"),
    "string-number": ('airspeed: "40"\n', "airspeed: must be a number, got '40'"),
    "sexagesimal": ("airspeed: 1:30\n", "airspeed: must be a number, got '1:30'"),
    "date-number": ("airspeed: 2023-01-01\n", "airspeed: must be a number"),
    "float-int": ("time: {substeps: 2.0}\n", "time.substeps: must be an integer, got 2"),
    "string-int": ("time: {substeps: '2'}\n", "time.substeps: must be an integer"),
    "int-bool": ("joints: {axis1: {axis: [0, 0, 1], latch: 1}}\n",
                 "joints.axis1.latch: must be true or false, got 1"),
    "list-number": ("airspeed: [40]\n", "airspeed: must be a number, got [40]"),
    "map-number": ("airspeed: {v: 40}\n", "airspeed: must be a number"),
    "null-number": ("airspeed: null\n", "airspeed: must be a number, got null"),
    "string-vector": ("wing: {cg: 'far'}\n", "wing.cg: must be a list"),
    # tags, anchors, merge keys
    "binary-tag": ("airspeed: !!binary aGVsbG8=\n", "is not accepted (only plain YAML data)"),
    "set-tag": ("airspeed: !!set {a, b}\n", "is not accepted"),
    "python-tag": ("airspeed: !!python/name:os.system\n", "is not accepted"),
    "timestamp-tag": ("airspeed: !!timestamp 2001-12-14\n", "is not accepted"),
    "local-tag": ("airspeed: !thing 3\n", "is not accepted"),
    "anchor": ("air: &a {density: 1.2}\n", "YAML anchors (&name) are not supported"),
    "alias": ("x: *a\n", "YAML aliases (*name) are not supported"),
    "merge-key": ("<<: {airspeed: 10}\n", "<<: unknown key"),
    "int-key": ("1: 2\n", "a key must be a string"),
    "list-key": ("? [a, b]\n: 1\n", "a mapping key must be a plain value"),
    "null-byte": ("airspeed: 1\x00\n", "invalid YAML"),
    "unclosed": ("airspeed: [1, 2\n", "invalid YAML"),
    # caps checked while parsing
    "deep-flow": ("assumptions: " + "[" * 200 + "]" * 200 + "\n", "nested deeper than 24 levels"),
    "deep-block": ("assumptions:\n" + "".join("  " * (i + 1) + f"k{i}:\n" for i in range(60)),
                   "nested deeper than 24 levels"),
    "many-nodes": ("assumptions: [" + "1," * 30000 + "1]\n", "more than 25000 YAML values"),
    "huge-int": ("airspeed: " + "9" * 5000 + "\n", "digits is too large"),
    "int-30-digits": ("airspeed: " + "1" * 30 + "\n", "integer of 30 digits is too large"),
    "hex-huge": ("airspeed: 0x" + "f" * 40 + "\n", "is too large"),
    "too-big": ("#" + "x" * 300_000 + "\n", "larger than the limit of 256000 bytes"),
    "overflow-inf": ("airspeed: 1e400\n", "airspeed: must be a finite number, got inf"),
    "nan": ("airspeed: .nan\n", "airspeed: must be a finite number, got nan"),
    "minus-inf": ("gravity: -.inf\n", "gravity: must be a finite number"),
    # plausibility bounds, the bound in the message
    "wing-mass-1e308": ("wing: {mass: 1e308}\n", "wing.mass: must be <= 1000, got 1e+308"),
    "wing-mass-neg": ("wing: {mass: -1}\n", "wing.mass: must be > 0, got -1"),
    "plate-mass": ("plate: {mass: 1e6}\n", "plate.mass: must be <= 1000"),
    "airspeed-1e200": ("airspeed: 1e200\n", "airspeed: must be <= 400, got 1e+200"),
    "inertia-1e200": ("wing: {inertia: {xx: 1e200}}\n",
                      "wing.inertia.xx: must be <= 1000000000000"),
    "inertia-si": ("wing: {inertia: {unit: kg*m^2, xx: 2e5, yy: 2e5, zz: 2e5}}\n",
                   "entries must be <= 10000 kg*m^2 in magnitude"),
    "inertia-mm": ("plate: {inertia: {unit: kg*mm^2, xx: 2e11, yy: 2e11, zz: 2e11}}\n",
                   "entries must be <= 1e+10 kg*mm^2"),
    "axis-1e200": ("joints: {axis1: {axis: [1e200, 0, 0]}}\n",
                   "joints.axis1.axis[0]: must be <= 1000"),
    "axis-zero": ("joints: {axis2: {axis: [0, 0, 0]}}\n", "must be a non-zero direction"),
    "axis-tiny": ("joints: {axis2: {axis: [1e-300, 0, 0]}}\n", "must be a non-zero direction"),
    "span-1e9": ("wing: {planform: {span: 1e9}}\n", "wing.planform.span: must be <= 100"),
    "thickness": ("wing: {planform: {thickness: 50}}\n", "thickness: must be <= 10"),
    "cg-far": ("wing: {cg: [1e5, 0, 0]}\n", "wing.cg[0]: must be <= 100"),
    "cg-short": ("wing: {cg: [0, 0]}\n", "wing.cg"),
    "damping": ("joints: {axis1: {axis: [0, 0, 1], damping: 1e9}}\n",
                "joints.axis1.damping: must be <= 10000"),
    "friction-neg": ("joints: {axis1: {axis: [0, 0, 1], friction: -1}}\n", "must be >= 0"),
    "dt-tiny": ("time: {dt: 1e-9}\n", "t_end / dt must be <= 2e6 steps"),
    "t-max-huge": ("time: {t_max: 1e300}\n", "time.t_max: must be <= 10000"),
    "substeps-work": ("time: {t_end: 100, substeps: 1000}\n", "<= 2e7 dynamics steps"),
    "torque-1e9": (DRIVE.replace("torque: 1}", "torque: 1e9}", 1),
                   "drive.axis1.torque: must be <= 10000"),
    "stiffness": ("backend: {kind: analytic, stiffness: [1e12, 0]}\n",
                  "backend.stiffness[0]: must be <= 1000000"),
    "gravity-1e3": ("gravity: 1e3\n", "gravity: must be <= 100"),
    "density": ("air: {density: 1e5}\n", "air.density: must be <= 100"),
    "rotation": ("wing: {stowed_attitude: [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}\n",
                 "must be a proper rotation matrix"),
    "deployed-before-stowed": ("joints: {axis1: {axis: [0, 0, 1], stowed_deg: 90, "
                               "deployed_deg: 10}}\n", "deployed_deg must be > stowed_deg"),
    # panel mesh memory
    "mesh-64x256": ("backend: {kind: panel, n_chord: 64, n_span: 256}\n",
                    "16384 panels needs about 69.8 GB of memory; the limit is 4 GB"),
    "mesh-40x200": ("backend: {kind: panel, n_chord: 40, n_span: 200}\n", "needs about 16.6 GB"),
    "mesh-huge-int": ("backend: {kind: panel, n_chord: 1099511627776}\n",
                      "backend.n_chord: must be <= 64"),
    # names and generated words
    "name-dash": ("name: -rf\n", "duplicate key 'name'"),
    "zone-q": ("fluent: {wing_zone: q}\n", "zone name 'q' is a Fluent TUI command word"),
    "zone-quit": ("fluent: {inlet_zone: quit}\n", "'quit' is a Fluent TUI command word"),
    "zone-EXIT": ("fluent: {outlet_zone: EXIT}\n", "'EXIT' is a Fluent TUI command word"),
    "zone-wall-yes": ("fluent: {wall_zones: [walls, 'yes']}\n", "'yes' is a Fluent TUI"),
    "case-file-dash": ("fluent: {case_file: -x.cas.h5}\n", "fluent.case_file: must match"),
    "zone-dash": ("fluent: {plate_zone: -plate}\n", "fluent.plate_zone: must match"),
    "description-long": ("description: " + "x" * 3000 + "\n", "at most 2000 characters"),
    "unknown-key": ("airspeeed: 10\n", "airspeeed: unknown key"),
    "backend-kind": ("backend: {kind: fluent}\n", "backend: must have 'kind' one of"),
}

# whole files (no HEAD): id -> (text, fragment)
FILES = {
    "name-leading-dash": ("base: paper_wing.yaml\nname: -rf\n", "name: must match"),
    "name-space": ("base: paper_wing.yaml\nname: 'a b'\n", "name: must match"),
    "name-65": ("base: paper_wing.yaml\nname: " + "x" * 65 + "\n", "name: must match"),
    "name-dotdot": ("base: paper_wing.yaml\nname: ../etc\n", "name: must match"),
    "name-100k": ("base: paper_wing.yaml\nname: " + "y" * 100_000 + "\n", "name: must match"),
    "base-dotdot": ("base: ../paper_wing.yaml\nname: ok\n", "base: must be a YAML file name"),
    "base-abs": ("base: /etc/passwd\nname: ok\n", "base: must be a YAML file name"),
    "base-int": ("base: 5\nname: ok\n", "base: must be a YAML file name"),
    "base-missing": ("base: nothere.yaml\nname: ok\n",
                     "base: nothere.yaml: no such file in the spec's folder"),
    "base-self": ("base: spec.yaml\nname: ok\n", "base: chain is deeper than 3 files"),
    "empty": ("", "the file is empty"),
    "list-top": ("- 1\n- 2\n", "the top level must be a mapping"),
    "scalar-top": ("just text\n", "the top level must be a mapping"),
    "many-errors": ("base: paper_wing.yaml\nname: ok\nairspeed: -1\ngravity: -1\n",
                    "gravity: must be >= 0"),
}


def _folder(tmp_path):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    return tmp_path


@pytest.mark.parametrize("key", list(SPECS))
def test_hostile_spec_is_refused(key, tmp_path, capsys):
    text, fragment = SPECS[key]
    folder = _folder(tmp_path)
    (folder / "spec.yaml").write_text(HEAD + text)
    assert_refused(capsys, folder, ["run", folder / "spec.yaml", "--out", folder / "out.h5"],
                   fragment)


@pytest.mark.parametrize("key", list(FILES))
def test_hostile_spec_file_is_refused(key, tmp_path, capsys):
    text, fragment = FILES[key]
    folder = _folder(tmp_path)
    (folder / "spec.yaml").write_text(text)
    err = assert_refused(capsys, folder, ["run", folder / "spec.yaml", "--out",
                                          folder / "out.h5"], fragment)
    assert "y" * 200 not in err  # a long value is cut in the message


def test_long_value_is_cut_in_the_message(tmp_path, capsys):
    folder = _folder(tmp_path)
    (folder / "spec.yaml").write_text(HEAD + "mode: '" + "z" * 100_000 + "'\n")
    err = assert_refused(capsys, folder, ["validate", folder / "spec.yaml"], "mode: must be one")
    assert len(err) < 400 and "..." in err


@pytest.mark.parametrize("kind", ["binary", "dir", "fifo", "dev-zero", "loop", "missing"])
def test_spec_that_is_not_a_text_file(kind, tmp_path, capsys):
    folder = _folder(tmp_path)
    spec = folder / "spec.yaml"
    fragment = {"binary": "not UTF-8 text", "dir": "not a regular file",
                "fifo": "not a regular file", "dev-zero": "not a regular file",
                "loop": "symlink loop", "missing": "no such file"}[kind]
    if kind == "binary":
        spec.write_bytes(b"name: \xff\xfe\x00ok\n")
    elif kind == "dir":
        spec.mkdir()
    elif kind == "fifo":
        os.mkfifo(spec)
    elif kind == "dev-zero":
        spec.symlink_to("/dev/zero")
    elif kind == "loop":
        spec.symlink_to(spec)
    assert_refused(capsys, folder, ["validate", spec], fragment)


@pytest.mark.parametrize("kind", ["symlink-out", "fifo", "dir-named-yaml"])
def test_base_outside_or_not_a_file(kind, tmp_path, capsys):
    folder = tmp_path / "specs"
    other = tmp_path / "elsewhere"
    folder.mkdir()
    other.mkdir()
    (other / "paper_wing.yaml").write_text(PAPER_WING)
    base = folder / "wing.yaml"
    if kind == "symlink-out":
        base.symlink_to(other / "paper_wing.yaml")
        fragment = "outside the spec's folder"
    elif kind == "fifo":
        os.mkfifo(base)
        fragment = "not a regular file"
    else:
        base.mkdir()
        fragment = "not a regular file"
    (folder / "spec.yaml").write_text("base: wing.yaml\nname: ok\n")
    assert_refused(capsys, tmp_path, ["validate", folder / "spec.yaml"], fragment)
