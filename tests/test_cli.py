import subprocess
import sys

import pytest

import lava_proprio
from lava_proprio.cli import main


def test_version_flag_prints_package_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert lava_proprio.__version__ in capsys.readouterr().out


def test_console_script_help_lists_subcommands(capsys):
    out = subprocess.run(
        [sys.executable, "-m", "lava_proprio", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "lava-proprio" in out
    assert "--version" in out
    # every subcommand, each with its one-line help
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("    ") and line.split()}
    commands = {"encode", "export", "info", "record", "report", "run", "simulate", "train", "verify"}
    assert commands <= listed, commands - listed
    for name in commands:
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
        assert capsys.readouterr().out.startswith(f"usage: lava-proprio {name}")


def test_no_command_prints_help_and_fails(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().out


def _subparsers():
    import argparse

    from lava_proprio.cli import build_parser

    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_simulate_and_run_flags_have_help_and_defaults():
    """Every option of `simulate` and `run` says what it does, and one with a default names it."""
    for name in ("simulate", "run"):
        sub = _subparsers()[name]
        for action in sub._actions:
            if not action.option_strings or action.dest == "help":
                continue
            flag = action.option_strings[-1]
            assert action.help, f"{name} {flag} has no help text"
            if action.default not in (None, False) and not action.required:
                assert f"default: {action.default}" in action.help, (
                    f"{name} {flag}: help does not name its default {action.default!r}")


def test_every_progress_bar_is_silenced_by_the_same_flag():
    """A command that draws a progress bar takes `--quiet` to silence it (and no other spelling,
    but for simulate's first name `--no-progress`, kept as an alias)."""
    subs = _subparsers()
    with_progress = {name for name, sub in subs.items()
                     if any("progress" in (a.help or "") for a in sub._actions)}
    assert {"encode", "record", "simulate", "train", "sweep", "verify"} <= with_progress
    for name in with_progress:
        flags = {f for a in subs[name]._actions if "progress" in (a.help or "") for f in a.option_strings}
        assert "--quiet" in flags and flags <= {"--quiet", "--no-progress"}, (name, flags)
    assert subs["simulate"].parse_args(["--out", "X.h5", "--no-progress"]).quiet
    assert subs["simulate"].parse_args(["--out", "X.h5", "--quiet"]).quiet
    assert not subs["simulate"].parse_args(["--out", "X.h5"]).quiet


@pytest.mark.parametrize("argv, hint", [
    (["train", "DATA.h5", "--model", "hybird", "--out", "RUN"], "unknown model 'hybird' (did you mean 'hybrid'?)"),
    (["train", "DATA.h5", "--model", "hybrid", "--snn", "cuba.rf_decai=0.1", "--out", "RUN"],
     "unknown SNN parameter(s): cuba.rf_decai (did you mean 'rf_decay'?)"),
    (["simulate", "--out", "X.h5", "--objects", "ornage"], "unknown object(s) ['ornage'] (did you mean 'orange'?)"),
    (["simulate", "--out", "X.h5", "--variation", "timng=0.1"],
     "unknown variation field(s) 'timng' (did you mean 'timing'?)"),
])
def test_a_misspelt_name_is_refused_with_the_closest_one(tmp_path, capsys, monkeypatch, argv, hint):
    monkeypatch.chdir(tmp_path)
    if argv[0] == "train":  # a real dataset, so that the name is what fails
        from lava_proprio.training.synthetic import write_synthetic_dataset

        write_synthetic_dataset(tmp_path / "DATA.h5", n_per_class=2, n_classes=2, n_sensors=2, steps=50, seed=0)
    assert main(argv) == 1
    assert hint in capsys.readouterr().err
    assert not (tmp_path / "X.h5").exists() and not (tmp_path / "RUN").exists()


def test_no_hint_when_nothing_is_close():
    from lava_proprio.errors import did_you_mean

    assert did_you_mean("zzz", ["hybrid", "cuba"]) == ""
    assert did_you_mean("cubaa", ["hybrid", "cuba"]) == " (did you mean 'cuba'?)"
