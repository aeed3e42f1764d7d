"""The run report: made from a bag alone, every section, every figure from the bag's data.

The golden bags (tuned, no validation sweep) and a crashed run (a golden bag cut in half, read
with recovery) go through `load_report_data` and `render_html`. The series the figures plot are
checked against the bag read independently, and each model curve against the fit the tuner
recorded: the A-pos hinge at the recorded half-width leaves exactly the recorded RMSE.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import html.parser
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from steertune_ros.bag.msgdefs import encode_message
from steertune_ros.bag.reader import BagReader
from steertune_ros.bag.writer import BagWriter
from steertune_ros.canbus.latency import HISTOGRAM_KEY, LatencyHistogram
from steertune_ros.core.experiments import Segment, array_from_message, records_from_array
from steertune_ros.core.plant import PlantConfig
from steertune_ros.core.tuning_rule import thesis_rule
from steertune_ros.core.tuning_search import SearchConfig, search_tuning
from steertune_ros.replay.inspect_bag import main as inspect_main
from steertune_ros.report.data import _search, load_report_data
from steertune_ros.report.render import (FIGURES, SECTIONS, compared_values, figures,
                                         render_html)
from steertune_ros.topics import BRIDGE_STATUS_NAME

DATA = Path(__file__).resolve().parents[1] / "data"
GOLDEN = sorted(p for p in DATA.iterdir() if (p / "metadata.yaml").is_file())
PNG = b"\x89PNG\r\n\x1a\n"


class _Page(html.parser.HTMLParser):
    """Section ids in order and the images (alt -> PNG bytes) of an HTML page."""

    def __init__(self):
        super().__init__()
        self.sections, self.images, self.text = [], {}, []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "section":
            self.sections.append(attrs.get("id"))
        if tag == "img":
            src = attrs.get("src", "")
            assert src.startswith("data:image/png;base64,"), "images are embedded"
            self.images[attrs.get("alt")] = base64.b64decode(src.split(",", 1)[1])
        for value in attrs.values():
            assert "http://" not in (value or "") and "https://" not in (value or "")

    def handle_data(self, data):
        self.text.append(data)


def parse(page: str) -> _Page:
    parser = _Page()
    parser.feed(page)
    parser.close()
    return parser


_cache = {}


def report(bag, **kw):
    key = (str(bag), tuple(sorted(kw.items())))
    if key not in _cache:
        data = load_report_data(bag, **kw)
        pngs = figures(data)
        _cache[key] = (data, pngs, render_html(data, pngs))
    return _cache[key]


def recorded_records(bag, topic):
    reader = BagReader(bag, recover=True)
    last = None
    for _, msg in reader.decoded(topic):
        last = msg
    return records_from_array(array_from_message(last)) if last is not None else []


@pytest.mark.parametrize("bag", GOLDEN, ids=[p.name for p in GOLDEN])
def test_golden_bag_report_has_every_section_and_figure(bag):
    data, pngs, page = report(bag)
    parsed = parse(page)
    assert parsed.sections == list(SECTIONS)
    summary = yaml.safe_load((bag / "autotune_summary.yaml").read_text())["tuning"]
    # no validation sweep in a golden bag; the search's figure where its tuner recorded it;
    # the control steps of the experiments' latency from the bridge's diagnostics
    recorded = {"ramp", "steps", "latency"} | (
        {"search"} if "landscape" in summary["search"] else set())
    assert set(pngs) == recorded
    for name in recorded:
        assert parsed.images[name] == pngs[name] and pngs[name].startswith(PNG)
        assert len(pngs[name]) > 10_000
    text = " ".join(parsed.text)
    # the vehicle config each bag was recorded with (tools/make_golden_bags)
    config = {"golden_delay": "sim_vehicle", "golden_multibody": "v0"}.get(
        bag.name, bag.name.replace("golden_", "sim_"))
    assert data.vehicle == f"simulated ({config}.yaml, seed 7)" and data.vehicle in text
    bridge = data.diagnostics[BRIDGE_STATUS_NAME]
    assert data.latency.total == int(bridge["latency_samples"]) > 1000
    assert data.verdict.kind == "tuned" and "tuned, no validation sweep" in text
    assert "No validation sweep in this bag." in text
    assert f"{summary['plant']['K']:.4g}" in text and f"{summary['deadband']['d_pos']:.4g}" in text
    assert f"controller --ros-args --params-file {bag / 'controller.yaml'}" in text


@pytest.mark.parametrize("bag", GOLDEN, ids=[p.name for p in GOLDEN])
def test_golden_bag_ramp_series_are_the_bag_and_the_model_is_the_recorded_fit(bag):
    data, _, _ = report(bag)
    summary = yaml.safe_load((bag / "autotune_summary.yaml").read_text())["tuning"]
    fits = summary["deadband"]["fits"]
    ramps = [r for r in recorded_records(bag, "/ramp_experiment/data")
             if r.segment in (Segment.RAMP_UP, Segment.RAMP_DOWN)]
    assert len(data.ramps) == len(ramps) == 4
    for series, rec in zip(data.ramps, ramps):
        t, u, y = rec.arrays()
        np.testing.assert_array_equal(series.u_valve, u)
        np.testing.assert_array_equal(series.angle, y)
        key = f"{series.kind}_{'pos' if series.direction > 0 else 'neg'}"
        if key not in fits:             # a ramp back down the tuner found no breakpoint in
            assert series.kind == "stop" and series.half_width is None
            assert series.fitted is None
            continue
        assert series.half_width == fits[key]["d_hat"]
        assert series.shift == summary["deadband"]["delay_shift_samples"]
        _, paired = series.paired()
        rmse = math.sqrt(float(np.mean((paired - series.fitted) ** 2)))
        assert rmse == pytest.approx(fits[key]["rmse"], rel=1e-6)


@pytest.mark.parametrize("bag", GOLDEN, ids=[p.name for p in GOLDEN])
def test_golden_bag_step_series_are_the_bag_and_the_model_fits_them(bag):
    data, _, _ = report(bag)
    summary = yaml.safe_load((bag / "autotune_summary.yaml").read_text())["tuning"]
    steps = [r for r in recorded_records(bag, "/step_experiment/data")
             if r.segment is Segment.STEP]
    assert len(data.steps) == len(steps) == len(summary["plant"]["fits"])
    for series, rec in zip(data.steps, steps):
        t, u, y = rec.arrays()
        np.testing.assert_array_equal(series.t, t)
        np.testing.assert_array_equal(series.angle, y)
        fit = summary["plant"]["fits"][series.key]
        assert series.fit["tau"] == fit["tau"] and series.u_lti == rec.u_lti
        # the recorded fit's curve through the measured response: residuals at the noise
        resid = series.angle[t > 0] - series.model[t > 0]
        assert math.sqrt(float(np.mean(resid ** 2))) < 2.0 * fit["rmse"]


@pytest.fixture(scope="module")
def crashed_bag(tmp_path_factory):
    """A run cut short mid-way: the golden delay bag's file cut in half (no tuner result)."""
    src = DATA / "golden_delay"
    root = tmp_path_factory.mktemp("crashed") / "crashed"
    root.mkdir()
    mcap = next(src.glob("*.mcap"))
    data = mcap.read_bytes()
    (root / mcap.name).write_bytes(data[: len(data) // 2])
    shutil.copy(src / "metadata.yaml", root / "metadata.yaml")
    return root


def test_crashed_run_report_says_not_tuned_and_shows_what_was_measured(crashed_bag):
    data, pngs, page = report(crashed_bag, recover=True)
    parsed = parse(page)
    assert parsed.sections == list(SECTIONS)
    assert data.verdict.kind == "not_tuned"
    # the ramp was done: its deadband is reported, the steps were cut short
    assert data.summary["stage"] == "deadband" and len(data.ramps) == 4
    assert "after the ramp" in data.verdict.reason
    text = " ".join(parsed.text)
    assert "not tuned" in text and f"{data.summary['deadband']['d_pos']:.4g}" in text
    assert "ramp" in pngs
    assert "controller --ros-args" not in text      # nothing to apply
    for name in pngs:
        assert parsed.images[name].startswith(PNG)
    assert set(pngs) <= set(FIGURES)


def test_inspect_report_writes_html_and_pngs(tmp_path, capsys):
    bag = DATA / "golden_fast"
    out = tmp_path / "fast.html"
    assert inspect_main([str(bag), "--report", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert parse(out.read_text()).sections == list(SECTIONS)
    assert out.stat().st_mode & 0o777 == 0o644
    assert inspect_main([str(bag), "--report", "--format", "png", "-o", str(tmp_path / "f")]) == 0
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == [
        "latency.png", "ramp.png", "search.png", "steps.png"]


def test_inspect_report_errors_are_one_line(tmp_path, capsys):
    assert inspect_main([str(tmp_path / "missing"), "--report"]) == 65
    err = capsys.readouterr().err.strip()
    assert err.startswith("inspect: ") and "\n" not in err
    out = tmp_path / "no" / "such" / "dir" / "r.html"
    assert inspect_main([str(DATA / "golden_fast"), "--report", "-o", str(out)]) == 64
    err = capsys.readouterr().err.strip()
    assert err.startswith("inspect: cannot write the report") and "\n" not in err


def test_compare_sets_the_runs_side_by_side(tmp_path, capsys):
    out = tmp_path / "cmp.html"
    assert inspect_main(["--compare", *map(str, GOLDEN), "-o", str(out)]) == 0
    page = out.read_text()
    parsed = parse(page)
    assert parsed.sections == ["table", "drift"] and parsed.images["comparison"].startswith(PNG)
    for bag in GOLDEN:
        tuning = yaml.safe_load((bag / "autotune_summary.yaml").read_text())["tuning"]
        values = compared_values(load_report_data(bag))
        assert values["K [rad/s]"] == tuning["plant"]["K"]
        assert values["start half-width - [V_max]"] == tuning["deadband"]["d_neg"]
        assert values["validation NRMSE"] is None            # no sweep in a golden bag
        assert f"{tuning['plant']['tau']:.4g}" in page
        assert html.escape(load_report_data(bag).vehicle) in page
    with pytest.raises(SystemExit) as usage:                    # several bags need --compare
        inspect_main([str(GOLDEN[0]), str(GOLDEN[1])])
    assert usage.value.code == 64
    assert capsys.readouterr().err.strip().endswith("one bag, or several with --compare")


def test_search_figure_from_the_recorded_search_and_a_malformed_one_is_a_note():
    small = SearchConfig(b0_factors=(1.0, 2.0), omega_factors=(0.8, 1.4, 2.2),
                         k_eso=(3.0, 5.0), deadband_scales=(1.0,), n_robust=3,
                         sweep_duration=40.0)
    model = PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54)
    result = search_tuning(model, thesis_rule(model.K, model.tau), delay_samples=17,
                           config=small)
    summary = {"search": yaml.safe_load(yaml.safe_dump(result.as_dict())),
               "controller": {"omega_cl": result.tuning.omega_cl, "k_eso": result.tuning.k_eso}}
    notes = []
    series = _search(summary, notes)
    assert notes == [] and series.nrmse.shape == (2, 3)
    assert series.checked.shape == (result.n_checked, 6)
    np.testing.assert_array_equal(series.omega_cl, result.landscape["omega_cl"])
    data, _, _ = report(GOLDEN[0])
    pngs = figures(dataclasses.replace(data, search=series))
    assert pngs["search"].startswith(PNG)
    summary["search"]["landscape"]["nrmse"] = [[1.0, "x"]]
    assert _search(summary, notes) is None and "not plotted" in notes[0]


def _string_cdr(text: str) -> bytes:
    return encode_message("std_msgs/msg/String", {"data": text})


def _bridge_bag(path, vehicle_name: str, histogram: str, t0_ns: int = 10**9):
    """A bag holding only what the bridge records: its configuration and one /diagnostics,
    from log time `t0_ns` on."""
    status = {"level": 0, "name": BRIDGE_STATUS_NAME, "message": "ok", "hardware_id": "",
              "values": [{"key": "valve_frames", "value": "12"},
                         {"key": HISTOGRAM_KEY, "value": histogram}]}
    with BagWriter(path) as w:
        w.add_topic("/can_bridge/config", "std_msgs/msg/String")
        w.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        w.write("/can_bridge/config", _string_cdr(yaml.safe_dump(
            {"node": "can_bridge", "parameters": {"vehicle_name": vehicle_name,
                                                  "interface": "socketcan", "channel": "can0",
                                                  "cmd_timeout": 0.1}})), t0_ns)
        w.write("/diagnostics", encode_message("diagnostic_msgs/msg/DiagnosticArray", {
            "header": {"stamp": {"sec": 2, "nanosec": 0}, "frame_id": ""},
            "status": [status]}), t0_ns + 10**9)
    return path


def test_health_section_plots_the_recorded_latency_and_names_the_vehicle(tmp_path):
    hist = LatencyHistogram()
    for ms in (0.8, 1.2, 1.3, 2.5, 2.6, 2.7, 40.0, 3000.0):
        hist.add(ms * 1e-3)
    data, pngs, page = report(_bridge_bag(tmp_path / "b", "loader 7", hist.encode()))
    assert data.vehicle == "loader 7" and data.notes == ()
    assert data.latency.counts == hist.counts and data.latency.edges_ms == hist.edges_ms
    parsed = parse(page)
    assert parsed.images["latency"] == pngs["latency"] and pngs["latency"].startswith(PNG)
    text = " ".join(parsed.text)
    assert "loader 7" in text and "valve_frames" in text
    assert "1.0 s of simulated time from t = 1.0 s" in text
    assert hist.encode() not in text                  # plotted, not printed
    unnamed, _, page = report(_bridge_bag(tmp_path / "u", "", hist.encode(),
                                          t0_ns=1_797_552_000 * 10**9))
    assert unnamed.vehicle.startswith("unnamed") and "socketcan channel can0" in unnamed.vehicle
    assert "1.0 s from 2026-12-18 00:00:00 UTC" in " ".join(parse(page).text)


def test_a_malformed_recorded_latency_histogram_is_a_note_not_a_figure(tmp_path):
    data, pngs, page = report(_bridge_bag(tmp_path / "m", "x", "0.1:3 0.2:x inf:0 max:1"))
    assert data.latency is None and "latency" not in pngs
    assert data.notes == ("control-step latency: not plotted (the latency histogram holds a "
                          "field that is not a number)",)
    assert "No control-step latency in this bag" in " ".join(parse(page).text)


@pytest.mark.parametrize("validation, expected", [
    ({"nrmse": 0.2, "hfr": "abc", "saturation": 0.0}, "hfr is not a number"),
    ([1, 2], "is not a YAML mapping")])
def test_report_refuses_a_malformed_validation_result_in_one_line(tmp_path, capsys, validation,
                                                                   expected):
    """The recorded validation result is untrusted like the rest of the bag: the checks
    inspect applies (`recording.check_validation`), not a traceback in the verdict."""
    bag = tmp_path / "bad"
    with BagWriter(bag) as w:
        w.add_topic("/controller/validation", "std_msgs/msg/String")
        w.write("/controller/validation", _string_cdr(yaml.safe_dump(validation)), 10**9)
    assert inspect_main([str(bag), "--report", "-o", str(tmp_path / "r.html")]) == 65
    err = capsys.readouterr().err.strip()
    assert err.startswith("inspect: /controller/validation") and expected in err
    assert "\n" not in err and not (tmp_path / "r.html").exists()


@pytest.mark.parametrize("config", [[1, 2], {"node": "can_bridge"},
                                    {"node": "can_bridge", "parameters": {"x": {"y": 1}}}])
def test_a_malformed_bridge_configuration_is_a_note_and_no_vehicle(tmp_path, config):
    """The bridge's recorded configuration is checked as replay checks it
    (`recording.check_config`): anything else is a note, not a vehicle name or a crash."""
    bag = tmp_path / "bad"
    with BagWriter(bag) as w:
        w.add_topic("/can_bridge/config", "std_msgs/msg/String")
        w.write("/can_bridge/config", _string_cdr(yaml.safe_dump(config)), 10**9)
    data = load_report_data(bag)
    assert data.vehicle.startswith("not recorded") and data.bridge == {}
    assert len(data.notes) == 1 and data.notes[0].startswith("/can_bridge/config")
