"""CLI manners: help matches the parser, progress only on a terminal, warnings on empty work."""

from __future__ import annotations

import argparse
import io
import re
import subprocess
import sys

import pytest

from orchestrator.cli import build_parser, show_progress, table3_lines


def _subparsers(parser: argparse.ArgumentParser, prefix: str = ""):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix}{name}", sub
                yield from _subparsers(sub, f"{prefix}{name} ")


COMMANDS = dict(_subparsers(build_parser()))


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_help_states_the_parser_defaults_and_documents_positionals(command):
    parser = COMMANDS[command]
    text = " ".join(parser.format_help().split())
    for action in parser._actions:
        if not action.option_strings:
            if not isinstance(action, argparse._SubParsersAction):
                assert action.help, f"{command}: positional {action.dest} has no help"
            continue
        if action.default is None or action.default is False or action.default == "==SUPPRESS==":
            continue  # a default computed at run time may be described in words
        stated = re.findall(r"\(default:? ([^)]*)\)", " ".join((action.help or "").split()))
        assert not stated, f"{command} {action.option_strings}: hand-written default {stated}"
        flag = action.option_strings[-1]
        i = text.index(flag + " ", text.index("options:"))
        assert f"(default: {action.default})" in text[i:], (command, flag)


def test_reproduce_help_says_two_workers_as_it_runs():
    parser = COMMANDS["reproduce"]
    assert parser.parse_args(["--out", "x"]).workers == 2
    assert "(default: 2)" in " ".join(parser.format_help().split())
    import inspect

    from orchestrator.app.reproduce import reproduce

    assert inspect.signature(reproduce).parameters["workers"].default == 2


class _Stream(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


@pytest.mark.parametrize(("argv", "tty", "expected"), [
    ([], True, True), ([], False, False), (["--progress"], False, True),
    (["--no-progress"], True, False), (["--quiet"], True, False),
    (["--quiet", "--progress"], True, False)])
def test_progress_follows_the_terminal_unless_forced(argv, tty, expected):
    args = build_parser().parse_args(["sweep", "s.yaml", "--out", "o.h5", *argv])
    assert show_progress(args, _Stream(tty)) is expected


@pytest.mark.slow
def test_no_progress_output_when_stderr_is_not_a_terminal(tmp_path):
    """A real sweep with stderr to a file: no bar, no carriage returns."""
    spec = tmp_path / "s.yaml"
    import shutil

    from .conftest import PAPER_DIR

    shutil.copy(PAPER_DIR / "paper_wing.yaml", tmp_path / "paper_wing.yaml")
    spec.write_text("base: paper_wing.yaml\nname: s\nbackend: {kind: vacuum}\n"
                    "time: {t_max: 0.1}\nsweep:\n  airspeed: [10.0, 20.0]\n")
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "sweep", str(spec), "--out",
                           str(tmp_path / "o.h5")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr and "case/s" not in proc.stderr and "%|" not in proc.stderr
    forced = subprocess.run([sys.executable, "-m", "orchestrator", "sweep", str(spec), "--out",
                             str(tmp_path / "p.h5"), "--progress"], capture_output=True,
                            text=True, timeout=120)
    assert forced.returncode == 0 and "%|" in forced.stderr  # the test above can fail


def test_table3_on_stdout_has_units_and_dashes():
    nan = float("nan")
    rows = [{"mode": "synchronous", "airspeed": 50.0, "deploy_time_s": 0.5, "T1_Nm": 0.55,
             "T2_Nm": 0.0, "paper_deploy_time_s": nan, "paper_T1_Nm": nan, "paper_T2_Nm": nan,
             "status": "ok (certified to 0.1 N*m)"},
            {"mode": "fixed-first", "airspeed": 50.0, "deploy_time_s": nan, "T1_Nm": nan,
             "T2_Nm": nan, "paper_deploy_time_s": 1.0, "paper_T1_Nm": 20.0, "paper_T2_Nm": 5.0,
             "status": "cannot deploy"}]
    lines = table3_lines(rows)
    text = "\n".join(lines)
    assert "nan" not in text.lower()
    assert "(m/s)" in lines[1] and "(s)" in lines[1] and "(N*m)" in lines[1]
    assert lines[2].split()[-5:] == ["paper:", "-", "-", "-", "ok"]
    assert lines[3].split()[2:5] == ["-", "-", "-"]
    assert lines[-1] == ("optimal at 50 m/s: synchronous (max T 0.55 N*m); "
                         "paper: fixed-first (20 N*m)")


def test_ingest_of_folders_without_fluent_output_warns_and_exits_1(tmp_path, cli):
    from orchestrator.io.fluent import generate
    from orchestrator.io.spec import load_case

    from .conftest import PAPER_DIR

    generate([load_case(PAPER_DIR / "synchronous_40.yaml")], tmp_path / "fl")
    code, out, err = cli("ingest", tmp_path / "fl", "--out", tmp_path / "f.h5")
    assert code == 1 and "incomplete" in out
    assert err.startswith("warning: ") and "nothing usable was ingested" in err
    code, _, err = cli("calibrate", tmp_path / "f.h5", "--out", tmp_path / "c.yaml")
    assert code == 2 and "have not produced output yet" in err and "first" not in err


@pytest.mark.slow
def test_report_compare_without_common_case_warns_and_exits_1(tmp_path, cli):
    from .conftest import PAPER_DIR

    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    for out, case in ((a, "synchronous_40"), (b, "fixed_first_40")):
        code, _, err = cli("run", PAPER_DIR / f"{case}.yaml", "--out", out, "--backend",
                           "vacuum")
        assert code == 0, err
    code, _, err = cli("report", a, "--compare", b, "--out", tmp_path / "rep")
    assert code == 1 and "warning: --compare: no complete case" in err
    assert (tmp_path / "rep" / "index.html").exists()
    code, _, err = cli("report", a, "--compare", a, "--out", tmp_path / "same")
    assert code == 0 and not err


def test_verbosity_flags_choose_the_diagnostics_not_the_output(tmp_path, cli):
    """-v adds debug lines on stderr, before or after the command; -q keeps warnings and
    errors, -qq errors only; stdout (the command's output) is the same in every case."""
    from orchestrator.io.fluent import generate
    from orchestrator.io.spec import load_case

    from .conftest import PAPER_DIR

    generate([load_case(PAPER_DIR / "synchronous_40.yaml")], tmp_path / "fl")  # no output
    spec = PAPER_DIR / "study.yaml"
    code, out, err = cli("validate", spec)
    assert code == 0 and err == "" and "valid sweep of 15 cases" in out
    for argv in (("-v", "validate", spec), ("validate", spec, "--verbose")):
        code, out_v, err = cli(*argv)
        assert code == 0 and out_v == out
        lines = err.splitlines()
        assert lines and all(line.startswith("debug: ") for line in lines)
        assert f"debug: {spec}: 15 case(s)" in lines
    missing = tmp_path / "missing.h5"
    for i, (flags, shown) in enumerate(((("-q",), True), (("-qq",), False),
                                        (("-q", "-q"), False))):
        code, _, err = cli(*flags, "report", missing, "--out", tmp_path / "r")
        assert code == 2 and err == f"error: {missing}: no such file\n"
        code, out, err = cli(*flags, "ingest", tmp_path / "fl", "--out", tmp_path / f"{i}.h5")
        assert code == 1 and "incomplete" in out
        assert err.startswith("warning: ") is shown and (err == "") is not shown
    assert cli("validate", spec)[2] == ""   # the default again: no debug lines


def test_python_warnings_become_one_warning_line(capsys):
    import logging
    import warnings

    from orchestrator.logs import configure, level_of

    with warnings.catch_warnings():  # restores pytest's own warning capture afterwards
        warnings.simplefilter("always")
        try:
            configure(level_of(0, 0))
            warnings.warn("surrogate s.h5: theta1 = 2 rad outside; clamped", stacklevel=1)
            assert capsys.readouterr().err == ("warning: surrogate s.h5: theta1 = 2 rad "
                                               "outside; clamped\n")
            configure(level_of(0, 2))
            warnings.warn("not shown", stacklevel=1)
            logging.getLogger("orchestrator.x").warning("not shown either")
            logging.getLogger("orchestrator.x").error("shown")
            assert capsys.readouterr().err == "error: shown\n"
        finally:
            logging.captureWarnings(False)
            configure(level_of(0, 0))


def test_report_workers_below_one_is_refused_before_anything_is_read(tmp_path, cli):
    code, out, err = cli("report", tmp_path / "missing.h5", "--out", tmp_path / "r",
                         "--workers", "0")
    assert code == 2 and err == "error: --workers: must be >= 1, got 0\n" and out == ""
    assert not (tmp_path / "r").exists()
