"""The package builds with colcon as ament_python and its executables run from the install tree.

The package sources are copied into ``<tmp>/src/steertune_ros`` next to a second package and
built with ``colcon build --packages-select steertune_ros`` (as the README says); then every
console script is resolved the way ``ros2 run`` resolves it
(``get_package_prefix`` + ``<prefix>/lib/<package>/<exe>``, executable), and ``autotune`` is
run from the install tree in a subprocess whose ``PYTHONPATH`` holds only the installed
site-packages (``install/setup.bash`` is not sourced: it fails under ``set -u``).
"""

from __future__ import annotations

import configparser
import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from .conftest import quick_params_file

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "steertune_ros"
PACKAGE_PATHS = ("package.xml", "setup.py", "setup.cfg", "resource", "steertune_ros", "config",
                 "launch")
EXECUTABLES = {"can_bridge", "ramp_experiment", "step_experiment", "tuner", "controller",
               "recorder", "sim_vehicle", "sim_bus", "autotune", "replay", "inspect"}
PY = f"python{sys.version_info.major}.{sys.version_info.minor}"


def _colcon() -> list:
    if importlib.util.find_spec("colcon.__main__") is not None:
        return [sys.executable, "-m", "colcon"]
    return [str(Path(sys.executable).with_name("colcon"))]


def _clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH",
                        "CMAKE_PREFIX_PATH")}
    env.update(extra)
    return env


class Workspace:
    def __init__(self, base: Path, build: subprocess.CompletedProcess):
        self.base = base
        self.build = build
        self.prefix = base / "install" / PACKAGE
        self.site_packages = self.prefix / "lib" / PY / "site-packages"

    def env(self, **extra) -> dict:
        """Environment of a shell that sourced the install tree (the parts that matter)."""
        return _clean_env(AMENT_PREFIX_PATH=str(self.prefix),
                          PYTHONPATH=str(self.site_packages), **extra)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Workspace:
    base = tmp_path_factory.mktemp("colcon_ws")
    src = base / "src" / PACKAGE
    src.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in PACKAGE_PATHS:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    other = base / "src" / "unrelated_pkg"           # --packages-select must leave it alone
    other.mkdir()
    (other / "package.xml").write_text(
        '<?xml version="1.0"?><package format="3"><name>unrelated_pkg</name>'
        '<version>0.0.0</version><description>x</description><maintainer email="a@b.c">a'
        '</maintainer><license>MIT</license><export><build_type>ament_cmake</build_type>'
        '</export></package>')                       # (no CMake here: building it fails)
    build = subprocess.run(
        _colcon() + ["--log-base", str(base / "log"), "build", "--base-paths", "src",
                     "--build-base", "build", "--install-base", "install",
                     "--packages-select", PACKAGE],
        cwd=base, env=_clean_env(COLCON_HOME=str(base / "colcon_home")),
        capture_output=True, text=True, timeout=300)
    return Workspace(base, build)


def test_colcon_builds_the_package_as_ament_python(workspace):
    ws = workspace
    assert ws.build.returncode == 0, ws.build.stdout + ws.build.stderr
    log = (ws.base / "log" / "latest_build" / "logger_all.log").read_text()
    assert f"with type 'ros.ament_python' and name '{PACKAGE}'" in log, \
        "colcon did not identify the package as ament_python (invalid package.xml?)"
    share = ws.prefix / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()
    assert (share / PACKAGE / "package.xml").is_file()
    for config in ("steering.dbc", "steertune.yaml", "sim_vehicle.yaml", "vehicles/v0.yaml",
                   "vehicles/v8.yaml", "vehicles/v0_chapter4.yaml"):
        assert (share / PACKAGE / "config" / config).is_file(), config
    assert (share / PACKAGE / "launch" / "steertune.launch.py").is_file()
    assert not (ws.base / "install" / "unrelated_pkg").exists()
    assert (ws.site_packages / PACKAGE / "nodes" / "controller.py").is_file()


def test_every_console_script_resolves_like_ros2_run(workspace, monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    ws = workspace
    (egg,) = ws.site_packages.glob(f"{PACKAGE}-*.egg-info")
    entry_points = configparser.ConfigParser()
    entry_points.read(egg / "entry_points.txt")
    assert set(entry_points["console_scripts"]) == EXECUTABLES

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(ws.prefix))
    prefix = Path(get_package_prefix(PACKAGE))
    assert prefix == ws.prefix
    assert (Path(get_package_share_directory(PACKAGE)) / "config" / "steering.dbc").is_file()
    for exe in sorted(EXECUTABLES):
        path = prefix / "lib" / PACKAGE / exe
        assert path.is_file(), f"ros2 run {PACKAGE} {exe}: {path} missing"
        assert os.access(path, os.X_OK), f"{path} is not executable"


def test_installed_autotune_help_uses_the_install_tree(workspace, tmp_path):
    ws = workspace
    exe = ws.prefix / "lib" / PACKAGE / "autotune"
    done = subprocess.run([str(exe), "--help"], cwd=tmp_path, env=ws.env(),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "--validation-duration" in done.stdout
    where = subprocess.run(
        [sys.executable, "-c", "import steertune_ros.config_paths as c; print(c.__file__); "
                               "print(c.config_file('steering.dbc'))"],
        cwd=tmp_path, env=ws.env(), capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    module, dbc = where.stdout.split()
    assert Path(module).is_relative_to(ws.site_packages)
    assert Path(dbc) == ws.prefix / "share" / PACKAGE / "config" / "steering.dbc"


def test_installed_autotune_runs_the_simulated_pipeline(workspace, tmp_path):
    ws = workspace
    out = tmp_path / "runs"
    exe = ws.prefix / "lib" / PACKAGE / "autotune"
    # No wall-clock limit here: autotune bounds each phase itself (--phase-timeout) and a busy
    # computer may take several times longer than an idle one.
    # the installed params file, with experiments short enough for a test of the installation
    params = quick_params_file(tmp_path, ws.prefix / "share" / PACKAGE / "config" /
                               "steertune.yaml")
    done = subprocess.run([str(exe), "--rule", "thesis", "--validation-duration", "0",
                           "--params-file", str(params), "--output-dir", str(out), "--quiet"],
                          cwd=tmp_path, env=ws.env(), capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    (bag,) = out.iterdir()
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = metadata["rosbag2_bagfile_information"]
    assert info["message_count"] > 0
    assert (bag / info["relative_file_paths"][0]).is_file()
    summary = yaml.safe_load((bag / "autotune_summary.yaml").read_text())
    assert summary["ok"] is True, summary["reason"]
    assert summary["tuning"]["status"] == "applied"
    assert Path(summary["params_file"]).is_file()

    # The installed replay and inspect read that bag like CI reads the golden ones.
    for exe, args, expect in (("replay", ["--mode", "tuner"], "PASS"),
                              ("inspect", [], "replayable: yes")):
        done = subprocess.run([str(ws.prefix / "lib" / PACKAGE / exe), *args, str(bag)],
                              cwd=tmp_path, env=ws.env(), capture_output=True, text=True)
        assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
        assert expect in done.stdout, done.stdout
