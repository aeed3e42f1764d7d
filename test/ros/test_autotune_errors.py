"""Every user error of autotune: one line on stderr, the documented exit status, nothing built
or recorded; and parameters that mean what they say (the params file wins over flag defaults).
"""

from __future__ import annotations

import pytest

from steertune_ros import cli
from steertune_ros.autotune import Autotune, build_parser, main

VEHICLE = "plant:\n  K: 0.145\n  tau: 0.1\n  delay: 0.05\n  d_pos: 0.5\n  d_neg: 0.5\n"


def refused(capsys, tmp_path, *argv, status=cli.USAGE) -> str:
    out = tmp_path / "runs"
    assert main(["--output-dir", str(out), "--validation-duration", "0", *argv]) == status
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if not line.startswith("[")]
    assert len(lines) == 1 and lines[0].startswith("autotune: "), captured.err
    assert "Traceback" not in captured.out + captured.err
    assert not out.exists(), "a refused start must leave no bag directory"
    return lines[0]


@pytest.mark.parametrize("text, says", [
    ("plant: 3\n", "must be a mapping with the key plant"),
    ("- 1\n- 2\n", "must be a mapping with the key plant"),
    ("K: 0.1\n", "must be a mapping with the key plant"),
    (VEHICLE.replace("  K: 0.145\n", ""), "plant lacks K"),
    (VEHICLE + "  colour: red\n", "unknown plant config keys ['colour']"),
    (VEHICLE + "extra: 1\n", "must be a mapping with the key plant"),
    (VEHICLE.replace("0.145", "fast"), "K must be a real number"),
    ("plant: [unclosed\n", "is not YAML"),
    ("model: rigid\n" + VEHICLE, "model must be synthetic or multibody, got 'rigid'"),
    ("model: multibody\nplant:\n  mass: 1.2\n", "plant lacks vehicle"),
    ("model: multibody\nplant:\n  vehicle: V9\n", "vehicle must be one of V0, V1"),
    ("model: multibody\nplant:\n  vehicle: V0\n  K: 0.1\n",
     "unknown multibody vehicle keys ['K']"),
    ("model: multibody\nplant:\n  vehicle: V0\n  delay: -1\n", "delay must be >= 0"),
])
def test_a_bad_vehicle_config_is_refused(capsys, tmp_path, text, says):
    config = tmp_path / "vehicle.yaml"
    config.write_text(text)
    assert says in refused(capsys, tmp_path, "--vehicle-config", str(config))


@pytest.mark.parametrize("text, says", [
    ("controller:\n  ros__parameters:\n    omega_cl: fast\n", "Controller: Trying to set"),
    ("can_bridge:\n  ros__parameters:\n    v_max_ma: 99999.0\n", "out of range"),
    ("can_bridge:\n  ros__parameters:\n    cmd_timeout: [1, 2\n", "Couldn't parse params file"),
    ("/**:\n  ros__parameters:\n    angle_min: -0.1\n    angle_max: 0.1\n", "no room to steer"),
])
def test_a_bad_params_file_is_refused(capsys, tmp_path, text, says):
    params = tmp_path / "params.yaml"
    params.write_text(text)
    assert says in refused(capsys, tmp_path, "--params-file", str(params))


def test_usage_errors(capsys, tmp_path):
    assert "no params file" in refused(capsys, tmp_path, "--params-file",
                                       str(tmp_path / "none.yaml"))
    assert "without --yes" in refused(capsys, tmp_path, "--interface", "socketcan")
    with pytest.raises(SystemExit) as exited:
        main(["--rule", "magic"])
    assert exited.value.code == cli.USAGE


def _started(tmp_path, *argv):
    """Build the run up to the point where the vehicle would start; return the bridge's
    effective valve limit and what was printed about safety."""
    args = build_parser().parse_args(["--output-dir", str(tmp_path), *argv])
    run = Autotune(args)
    try:
        run._start()
        return run.bridge.get_parameter("v_max_ma").value, run.search
    finally:
        run.shutdown()


def test_the_params_file_wins_over_flag_defaults_and_given_flags_win(tmp_path, capsys):
    params = tmp_path / "params.yaml"
    params.write_text("can_bridge:\n  ros__parameters:\n    v_max_ma: 400\n")   # an integer
    assert _started(tmp_path, "--params-file", str(params))[0] == 400.0
    assert "safety: valve limit 400 mA" in capsys.readouterr().out
    assert _started(tmp_path, "--params-file", str(params), "--v-max-ma", "300")[0] == 300.0
    assert "safety: valve limit 300 mA" in capsys.readouterr().out


def test_the_thesis_rule_runs_without_the_search_unless_asked(tmp_path):
    def search(*argv):
        return Autotune(build_parser().parse_args(["--output-dir", str(tmp_path), *argv])).search
    assert search() is True
    assert search("--rule", "thesis") is False
    assert search("--rule", "thesis", "--search") is True
    assert search("--no-search") is False


def test_ros_arguments_are_taken_from_anywhere_on_the_command_line(capsys, tmp_path):
    """A ``--ros-args`` section reaches the nodes (a value out of range is refused by them);
    what follows its closing ``--`` is autotune's own again, so a bad flag there is a usage
    error, not something handed to rcl."""
    assert "out of range" in refused(capsys, tmp_path, "--ros-args", "-p", "v_max_ma:=99999.0",
                                     "--", "--seed", "3")
    with pytest.raises(SystemExit) as exited:
        main(["--ros-args", "-p", "v_max_ma:=400.0", "--", "--bogus"])
    assert exited.value.code == cli.USAGE
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err
