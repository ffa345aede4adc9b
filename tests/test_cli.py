import argparse
import io
import json
import os
import re
import subprocess
import sys

import pytest

from camplan.core.cli import main, parse_counts


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.slow
def test_optimize_json_and_files(tmp_path):
    code, out, err = run(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "3",
        "--grid-step",
        "100",
        "--restarts",
        "2",
        "--out",
        str(tmp_path / "l.json"),
        "--csv",
        str(tmp_path / "l.csv"),
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert len(doc["cameras"]) == 3 and doc["objective"]["value"] > 0
    assert json.loads((tmp_path / "l.json").read_text())["cameras"] == doc["cameras"]
    assert (tmp_path / "l.csv").read_text().startswith("camera,x_mm,y_mm,z_mm,lens,")
    assert "restart" in err  # progress goes to stderr

    code, out2, err2 = run("evaluate", str(tmp_path / "l.json"), "--json")
    assert code == 0, err2
    assert json.loads(out2)["objective"]["value"] == pytest.approx(doc["objective"]["value"])


def test_fix_counts_towards_cameras_and_all_fixed_just_scores():
    code, out, err = run(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "2",
        "--grid-step",
        "100",
        "--fix",
        "0,0",
        "--fix",
        "1000,0,5000",
        "--json",
    )
    assert code == 0, err
    cams = json.loads(out)["cameras"]
    assert [(c["x"], c["y"], c["z"], c["fixed"]) for c in cams] == [
        (0, 0, 4000, True),
        (1000, 0, 5000, True),
    ]
    assert json.loads(out)["solver"]["iterations"] == 0


def test_sweep_json():
    code, out, err = run(
        "sweep",
        "--preset",
        "f180-2006",
        "--cameras",
        "2-4",
        "--grid-step",
        "100",
        "--restarts",
        "2",
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert [r["n"] for r in doc["rows"]] == [2, 3, 4]
    assert doc["fit"]["a"] > 0 and doc["fit"]["b"] > 0
    assert all(r["feasible"] is True and r["violations"] == [] for r in doc["rows"])


def test_a_sweep_whose_layouts_break_the_mounting_constraints_says_so(tmp_path):
    """Three or four cameras 3 m apart cannot all hang in a 1 m square: each row says what
    breaks, the command refuses to write it as optimize does, unless --allow-violations."""
    from camplan.core import usecases
    from camplan.core.solver import run as drain

    argv = ["sweep", "--preset", "f180-2006", "--cameras", "3-4", "--grid-step", "100",
            "--restarts", "2",
            "--region", "-500,-500,500,500", "--min-spacing", "3000"]  # fmt: skip
    out = tmp_path / "sweep.json"
    code, text, err = run(*argv, "--out", str(out))
    assert code == 2 and not out.exists()
    assert "the layouts of N = 3, 4 break mounting constraints" in err
    assert "--allow-violations writes them" in err
    assert "    NOT MET: camera 1 lies outside every allowed region" in text
    assert "(through N = 3, 4 too, whose layouts are NOT MET above)" in text
    code, text, err = run(*argv, "--allow-violations", "--out", str(out), "--json")
    assert code == 3, err  # written, and what they miss is said
    assert "camplan: N = 3: NOT MET: camera 1 lies outside every allowed region" in err
    rows = json.loads(out.read_text())["rows"]
    assert [r["feasible"] for r in rows] == [False, False]
    # the rows' findings are those of the layouts the core's sweep makes for the same plan
    from camplan.core.cli.args import plan_from_args
    from camplan.core.cli.parser import build_parser

    plan, _ = plan_from_args(build_parser().parse_args(argv), io.StringIO())
    swept = drain(usecases.sweep_steps(plan, [3, 4]))
    for r in rows:
        assert r["violations"] == list(swept.layout(r["n"]).violations) != []


def test_a_fit_that_rises_with_the_count_reads_plus():
    from camplan.core.words import fit_words

    assert fit_words(24.82841, 0.11441) == "E''' = 24.8284 exp(-0.1144 N)"
    assert fit_words(24.82841, -0.11441) == "E''' = 24.8284 exp(+0.1144 N)"
    assert fit_words(3.0, -0.5, 3) == "E''' = 3.000 exp(+0.500 N)"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["optimize", "--cameras", "0"], "n_cameras"),
        (["optimize", "--cameras", "2", "--height", "100"], "camera_height"),
        (["optimize", "--cameras", "2", "--grid-step", "-5"], "grid_step"),
        (["optimize", "--cameras", "2", "--fix", "1,x"], "--fix"),
        (["optimize", "--cameras", "1", "--fix", "0,0", "--fix", "1,1"], "--fix"),
        (["optimize", "--cameras", "2", "--distribution", "/nonexistent.npz"], "no such file"),
        (["optimize", "--cameras", "2", "--set", "length=abc"], "--set"),
        (["evaluate", "/nonexistent.json"], "no such file"),
        (["sweep", "--cameras", "9-2"], "--cameras"),
        (["optimize", "--cameras", "two"], "invalid int"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, words):
    code, out, err = run(*argv)
    assert code == 2
    assert words in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_parse_counts():
    assert parse_counts("2-9") == list(range(2, 10))
    assert parse_counts("2,4,6") == [2, 4, 6]
    assert parse_counts("5") == [5]


def test_console_script_runs():
    """The installed ``camplan`` script and ``python -m camplan.core.cli`` are the same
    program: the version, and a help that names every command."""
    from pathlib import Path

    from camplan.core import __version__

    script = Path(sys.executable).with_name("camplan")
    assert script.exists(), "the console script is installed beside the interpreter"
    for cmd in ([str(script)], [sys.executable, "-m", "camplan.core.cli"]):
        p = subprocess.run([*cmd, "--version"], capture_output=True, text=True)
        assert p.returncode == 0 and p.stdout == f"camplan {__version__}\n", p.stderr
        h = subprocess.run([*cmd, "--help"], capture_output=True, text=True)
        assert h.returncode == 0 and h.stderr == ""
        assert re.findall(r"^    (\w+)", h.stdout, re.M) == [
            "gui", "sheet", "optimize", "evaluate", "calibration", "sweep", "cover", "replay",
            "logs", "distribution",
        ]  # fmt: skip


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["optimize"],
        ["evaluate"],
        ["sweep"],
        ["cover"],
        ["logs"],
        ["logs", "info"],
        ["distribution"],
        ["gui"],
    ],
)
def test_every_help_is_complete(argv):

    from camplan.core.cli import build_parser

    code, out, err = run(*argv, "--help")
    assert code == 0 and out.startswith("usage: camplan")
    # every option and every command of that parser carries a help text
    parser = build_parser()
    for name in argv:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    assert parser.description or not argv
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            assert all(c.help for c in action._choices_actions)
        elif action.option_strings:
            assert action.help, f"{argv}: no help for {action.option_strings}"


@pytest.mark.parametrize(
    "argv",
    [
        ["distribution", "a.log", "b.log", "--out", "d.npz", "--team", "blue", "--mirror"],
        ["distribution", "a.log", "--out", "d.npz", "--set", "length=9000", "--rate", "5"],
        ["optimize", "--cameras", "4", "--preset", "ssl-div-a", "--fix", "-2000,1000"],
        ["sweep", "--cameras", "2-4", "--seed", "3"],
        ["evaluate", "plan.json", "--json"],
        ["cover", "--cameras", "4", "--height", "5000"],
        ["replay", "p.json", "--log", "a.log", "--uniform"],
        ["logs", "info", "a.log", "--no-cache"],
        ["sheet", "p.json", "--out", "s.pdf"],
        ["gui", "--layout", "p.json", "--size", "800x600"],
    ],
)
def test_the_parser_of_one_command_parses_as_the_whole_parser(argv):
    """main() builds only the chosen command's parser (start-up): the same namespace as the
    parser of every command, and the same help and errors."""
    import contextlib

    from camplan.core.cli.parser import COMMANDS, build_parser

    whole, one = build_parser(), build_parser(argv[0])
    assert vars(one.parse_args(argv)) == vars(whole.parse_args(argv))
    sub = next(a for a in one._actions if isinstance(a, argparse._SubParsersAction))
    assert list(sub.choices) == [argv[0]]  # the others were not built
    assert list(COMMANDS) == list(
        next(a for a in whole._actions if isinstance(a, argparse._SubParsersAction)).choices
    )
    for bad in (argv[:1] + ["--no-such-option"], argv[:1] + ["--help"]):
        texts = []
        for parser in (whole, one):
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
                with pytest.raises(SystemExit) as e:
                    parser.parse_args(bad)
            texts.append((e.value.code, buf.getvalue()))
        assert texts[0] == texts[1] and texts[0][1]


def _interrupt_after_progress(argv, tmp_path, marker):
    """Run camplan, send SIGINT once stderr shows ``marker``; (returncode, stderr)."""
    import signal
    import time

    p = subprocess.Popen(
        [sys.executable, "-m", "camplan.core.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []
    t0 = time.monotonic()
    for line in p.stderr:
        lines.append(line)
        if marker in line:
            p.send_signal(signal.SIGINT)
            break
        assert time.monotonic() - t0 < 120, "no progress"
    rest = p.stderr.read()
    p.stderr.close()
    return p.wait(timeout=60), "".join(lines) + rest


@pytest.mark.slow
def test_ctrl_c_during_optimize_keeps_the_best_layout(tmp_path):
    """Ctrl-C during a solve, even inside a numba kernel, exits 130 with the best layout so
    far written and no traceback."""
    out = tmp_path / "x.json"
    argv = ["optimize", "--preset", "f180-2006", "--cameras", "9", "--grid-step", "20",
            "--restarts", "500",
            "--out", str(out)]  # fmt: skip
    code, err = _interrupt_after_progress(argv, tmp_path, "2 of 500 restarts done")
    assert code == 130, err
    assert "Traceback" not in err and "interrupted, best so far kept" in err
    d = json.loads(out.read_text())
    assert d["solver"]["cancelled"] is True and 2 <= d["solver"]["restarts"] < 500
    assert d["objective"]["value"] > 0 and len(d["cameras"]) == 9


@pytest.mark.slow
def test_ctrl_c_during_sweep_keeps_the_counts_solved(tmp_path):
    out = tmp_path / "s.json"
    argv = ["sweep", "--preset", "f180-2006", "--cameras", "2-9", "--grid-step", "20",
            "--restarts", "100",
            "--out", str(out)]  # fmt: skip
    code, err = _interrupt_after_progress(argv, tmp_path, "N=4: ")
    assert code == 130, err
    assert "Traceback" not in err
    d = json.loads(out.read_text())
    assert d["cancelled"] is True and [r["n"] for r in d["rows"]][:2] == [2, 3]


def test_sweep_of_one_count_prints_strict_json():
    code, out, err = run("sweep", "--preset", "f180-2006", "--cameras", "2", "--grid-step",
                         "200", "--restarts", "1", "--json", "--quiet")  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["fit"] == {"a": None, "b": None, "model": "E''' = a exp(-b N)"}


@pytest.mark.parametrize("where", ["build_parser", "check_outputs", "check_environment"])
def test_ctrl_c_while_the_options_are_read_is_one_line(monkeypatch, where):
    """A Ctrl-C that lands while the parser is being built or the outputs and the
    environment are checked (a slow start) is the same one line and exit 130 as later
    ones, not a traceback."""
    import io
    import sys

    import camplan.core.cli as cli_pkg

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # restored afterwards
    monkeypatch.setattr(cli_pkg, where, interrupted)
    out, err = io.StringIO(), io.StringIO()
    assert cli_pkg.main(["optimize", "--cameras", "1"], out, err) == 130
    assert err.getvalue() == "camplan: interrupted\n" and out.getvalue() == ""


def test_a_closed_pipe_ends_the_command_quietly_with_its_files_written(tmp_path):
    """`camplan optimize ... 2>&1 | head -1`: the progress pipe closes after one line. The
    solve goes on (its progress unsaid), the layout is written, the command ends with 141
    (128 + SIGPIPE) and no traceback; before, the closed pipe left the restarts' threads
    waiting on a full queue and the process never ended."""
    out = tmp_path / "x.json"
    argv = ["optimize", "--preset", "f180-2006", "--cameras", "4", "--restarts", "12", "--out",
            str(out)]  # fmt: skip
    env = {**os.environ, "CAMPLAN_THREADS": "2"}
    p = subprocess.Popen(
        [sys.executable, "-m", "camplan.core.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=env,
    )
    first = p.stdout.readline()
    p.stdout.close()  # the reader goes away, as head does
    code = p.wait(timeout=300)
    assert b"restarts done" in first
    assert code == 141
    d = json.loads(out.read_text())
    assert d["solver"]["restarts"] == 12 and d["solver"]["cancelled"] is False
    assert len(d["cameras"]) == 4 and d["objective"]["value"] > 0


class _Closed(io.StringIO):
    def write(self, s):
        raise BrokenPipeError(32, "Broken pipe")


def test_progress_to_a_closed_stderr_does_not_stop_the_solve(tmp_path):
    out = tmp_path / "x.json"
    stdout = io.StringIO()
    code = main(["optimize", "--preset", "f180-2006", "--cameras", "3", "--restarts", "4",
                 "--out", str(out)],
                stdout=stdout, stderr=_Closed())  # fmt: skip
    assert code == 0
    assert json.loads(out.read_text())["solver"]["restarts"] == 4
    assert "E'''" in stdout.getvalue()


def test_a_closed_stdout_ends_with_141_and_nothing_written_to_it(tmp_path):
    err = io.StringIO()
    code = main(["optimize", "--preset", "f180-2006", "--cameras", "3", "--restarts", "2",
                 "--json"],
                stdout=_Closed(), stderr=err)  # fmt: skip
    assert code == 141
    assert "Traceback" not in err.getvalue() and "error" not in err.getvalue()


def test_fixed_cameras_outside_the_constraints_are_said_not_judged(tmp_path):
    """Fixed cameras hang where the venue has them: never violations, but what they would
    break is said (text, JSON, the crew sheet's lines, the window's header), and two fixed
    cameras closer than the spacing are not "at the minimum spacing"."""
    from camplan.core.io.crew import summary_lines
    from camplan.core.io.layout import Layout

    lay = tmp_path / "fixed.json"
    code, text, err = run("optimize", "--preset", "ssl-div-a", "--camera", "none", "--cameras",
                          "3", "--restarts", "2", "--fix", "0,0", "--fix", "100,0",
                          "--min-spacing", "1000", "--region", "-6600,-4800,-1000,4800",
                          "--out", str(lay))  # fmt: skip
    assert code == 0, err
    assert "at the minimum spacing" not in text
    notes = [ln for ln in text.splitlines() if ln.startswith("note: ")]
    assert notes == [
        "note: camera 1 lies outside every allowed region (fixed, so not judged: it hangs "
        "where the venue has it)",
        "note: camera 2 lies outside every allowed region (fixed, so not judged: it hangs "
        "where the venue has it)",
        "note: cameras 1 and 2 are 100 mm apart, less than 1000 (fixed, so not judged: they "
        "hang where the venue has them)",
    ]
    doc = json.loads(lay.read_text())
    assert doc["feasible"] is True and doc["violations"] == []
    assert doc["fixed_notes"] == [n[len("note: ") : n.index(" (fixed")] for n in notes]
    back = Layout.load(lay)
    assert list(back.fixed_notes) == doc["fixed_notes"] and back.feasible
    said = [ln for ln in summary_lines(back) if ln.startswith("Fixed cameras")]
    assert said == ["Fixed cameras (not judged, where the venue has them): "
                    + "; ".join(doc["fixed_notes"])]  # fmt: skip


def test_the_polish_line_gives_the_objective_of_the_result_as_written(tmp_path):
    """The compass polish judges points 1 mm further inside the views than the result:
    its line also gives the result's own objective, the one the summary and file show."""
    out = tmp_path / "p.json"
    code, text, err = run("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--camera",
                          "BFS-U3-51S5C-C-f6", "--restarts", "2", "--grid-step", "100",
                          "--out", str(out))  # fmt: skip
    assert code == 0, err
    line = next(ln for ln in err.splitlines() if ln.startswith("polish ("))
    from camplan.core.words import mm

    shown = mm(json.loads(out.read_text())["objective"]["minimised"]["value"])
    assert line.endswith(f"which scores {shown} as written)")
    assert f"objective {shown}" in text


def test_no_output_writes_over_the_distribution_a_plan_names(tmp_path):
    """No output replaces the distribution a plan names (`optimize --plan p.json --out
    D.npz`, D.npz the plan's): the command refuses, and the plan stays readable."""
    import numpy as np

    from camplan.core import Distribution, Scenario

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    dist = tmp_path / "D.npz"
    Distribution(sc.raster.x, sc.raster.y, np.ones(sc.raster.shape), source="made").save(dist)
    plan = tmp_path / "p.json"
    code, _, err = run("optimize", "--preset", "f180-2006", "--cameras", "2", "--restarts", "1",
                       "--quiet", "--distribution", str(dist), "--out", str(plan))  # fmt: skip
    assert code == 0, err
    kept = dist.read_bytes()
    for argv in (
        ["optimize", "--plan", str(plan), "--out", str(dist)],
        ["optimize", "--plan", str(plan), "--csv", str(dist)],
        ["sweep", "--plan", str(plan), "--cameras", "2-3", "--out", str(dist)],
        ["sheet", str(plan), "--out", str(dist)],
        ["gui", "--layout", str(plan), "--save", str(dist)],
    ):
        code, out, err = run(*argv)
        assert code == 2 and err.count("\n") == 1, (argv, err)
        assert f"is the robot distribution that {plan} names ({dist})" in err, err
        assert "camplan never writes over an input" in err
    assert dist.read_bytes() == kept
    # a plan file that cannot be read names no file: the command says what is wrong
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    code, _, err = run("optimize", "--plan", str(bad), "--out", str(tmp_path / "o.json"))
    assert code == 2 and "bad.json" in err and "never writes" not in err
