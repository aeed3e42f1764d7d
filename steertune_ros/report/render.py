"""A run report as one self-contained HTML file (figures embedded as PNG), or as PNG files.

Sections, in order: verdict and next steps; what was identified and chosen; the ramps
(thesis Figure 3.5: angle against valve command, the A-pos model, the half-widths); the steps
(Figure 3.10: response and fitted model, residuals below); the validation sweep (Figure 3.12:
reference and angle, tracking error, valve command against its limits, the controller
output's spectrum with the HFR cut); the tuning search; the run's health (the CAN bridge's
control-step latency histogram, CAN counters and faults from /diagnostics). A figure whose
data the bag lacks is replaced by a line saying so.
Every array comes from `data.load_report_data`.
"""

from __future__ import annotations

import base64
import datetime
import html
import io
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import __version__  # noqa: E402
from ..canbus.latency import HISTOGRAM_KEY  # noqa: E402
from ..core.metrics import (HFR_MAX, NRMSE_MAX, SATURATED, SATURATION_MAX,  # noqa: E402
                             hfr_cutoff)
from .data import ReportData  # noqa: E402

__all__ = ["FIGURES", "SECTIONS", "COMPARED", "figures", "render_html", "write_page",
           "write_report", "write_pngs", "compared_values", "render_comparison"]

SECTIONS = ("verdict", "identified", "ramp", "steps", "validation", "search", "health")
"""HTML ids of the report's sections, in order."""

FIGURES = ("ramp", "steps", "validation", "search", "latency")
"""Figures a report can hold, by name (PNG file stem with ``--format png``)."""

_DPI = 90
# Figures are laid out with fixed margins: matplotlib's tight_layout took a third of the
# report's time (bench/bench_report.py).


def _ramp_figure(data: ReportData):
    starts = [r for r in data.ramps if r.kind == "start"]
    if not starts:
        return None
    directions = sorted({r.direction for r in data.ramps}, reverse=True)
    applied = (data.summary or {}).get("deadband") or {}
    fig, axes = plt.subplots(1, len(directions), figsize=(5.2 * len(directions), 3.8),
                             squeeze=False)
    for ax, direction in zip(axes[0], directions):
        for ramp in (r for r in data.ramps if r.direction == direction):
            u, y = ramp.paired()
            up = ramp.kind == "start"
            ax.plot(np.abs(u), y, ".", ms=1.5, color="C0" if up else "C1",
                    label=f"angle, ramp {'up' if up else 'down'}")
            if ramp.fitted is not None:
                ax.plot(np.abs(u), ramp.fitted, "-", lw=1.2, color="C3" if up else "C2",
                        label=f"A-pos model ({ramp.kind})")
            if ramp.half_width is not None:
                ax.axvline(ramp.half_width, ls="--", lw=1, color="C3" if up else "C2",
                           label=f"{ramp.kind} half-width {ramp.half_width:.4f}")
        side = "pos" if direction > 0 else "neg"
        for key, style, label in ((f"d_{side}", ":", "start"), (f"d_stop_{side}", "-.", "stop")):
            value = applied.get(key)
            if isinstance(value, float) and math.isfinite(value):
                ax.axvline(value, ls=style, lw=1, color="k",
                           label=f"tuner's {label} {value:.4f} (ramp and steps)")
        ax.set_title(f"ramp, direction {direction:+d}")
        ax.set_xlabel("|valve command| [V_max], paired with the delayed angle")
        ax.set_ylabel("angle [rad]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.92, wspace=0.22)
    return fig


def _step_figure(data: ReportData):
    if not data.steps:
        return None
    n = len(data.steps)
    cols = min(n, 4)
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(2 * rows, cols, figsize=(3.4 * cols, 2.9 * rows),
                             squeeze=False, gridspec_kw={"height_ratios": [3, 1] * rows})
    for i, step in enumerate(data.steps):
        ax, res = axes[2 * (i // cols), i % cols], axes[2 * (i // cols) + 1, i % cols]
        ax.plot(step.t, step.angle, ".", ms=1.5, color="C0", label="angle")
        if step.model is not None:
            ax.plot(step.t, step.model, "-", color="C3", lw=1.2, label="fit")
            res.plot(step.t, step.angle - step.model, ".", ms=1.0, color="C3")
        fit = step.fit
        title = f"{step.key}: u {step.u_lti:+.2f}"
        if "tau" in fit:
            title += f"  tau {fit['tau']:.3f} s"
        if "theta" in fit:
            title += f"  theta {fit['theta']:.3f} s"
        ax.set_title(title, fontsize=8)
        ax.grid(alpha=0.3)
        res.grid(alpha=0.3)
        res.set_xlabel("t from onset [s]", fontsize=8)
        if i % cols == 0:
            ax.set_ylabel("angle [rad]", fontsize=8)
            res.set_ylabel("residual", fontsize=8)
        if i == 0:
            ax.legend(fontsize=7)
    for j in range(n, rows * cols):
        axes[2 * (j // cols), j % cols].set_visible(False)
        axes[2 * (j // cols) + 1, j % cols].set_visible(False)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.07, top=0.95, hspace=0.75, wspace=0.3)
    return fig


def _validation_figure(data: ReportData):
    sweep = data.sweep
    if sweep is None:
        return None
    fig, axes = plt.subplots(4, 1, figsize=(10, 9))
    axes[0].plot(sweep.t, sweep.reference, lw=1, label="reference")
    axes[0].plot(sweep.t, sweep.angle, lw=1, label="angle")
    axes[0].set_ylabel("[rad]")
    axes[0].legend(fontsize=8)
    axes[1].plot(sweep.t, sweep.reference - sweep.angle, lw=0.8, color="C3")
    axes[1].set_ylabel("error [rad]")
    axes[2].plot(sweep.t, sweep.u_valve, lw=0.6, color="C2", label="valve command")
    for limit in (-SATURATED, SATURATED):
        axes[2].axhline(limit, ls="--", lw=0.8, color="k")
    axes[2].set_ylabel("valve [V_max]")
    axes[2].set_xlabel("t from the sweep's start [s]")
    u = sweep.u_comp - np.mean(sweep.u_comp)
    Ts = float(np.median(np.diff(sweep.t))) if sweep.t.size > 1 else 0.01
    freq = np.fft.rfftfreq(u.size, Ts)
    power = np.abs(np.fft.rfft(u)) ** 2
    axes[3].semilogy(freq[1:], power[1:] + 1e-30, lw=0.7)
    axes[3].axvline(hfr_cutoff(sweep.f_ref_max), ls="--", color="C3",
                    label=f"HFR cut {hfr_cutoff(sweep.f_ref_max):.2f} Hz")
    axes[3].set_xlabel("frequency [Hz]")
    axes[3].set_ylabel("|U_comp|^2")
    axes[3].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.98, hspace=0.4)
    return fig


def _search_figure(data: ReportData):
    search = data.search
    if search is None:
        return None
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    grid = np.ma.masked_invalid(search.nrmse)
    mesh = ax.pcolormesh(np.arange(search.omega_cl.size + 1) - 0.5,
                         np.arange(search.k_eso.size + 1) - 0.5, grid, cmap="viridis_r",
                         shading="flat")
    fig.colorbar(mesh, ax=ax, label="best nominal NRMSE")
    ax.set_xticks(np.arange(search.omega_cl.size), [f"{w:.2g}" for w in search.omega_cl],
                  fontsize=7)
    ax.set_yticks(np.arange(search.k_eso.size), [f"{k:g}" for k in search.k_eso], fontsize=7)
    ax.set_xlabel("omega_CL [rad/s]")
    ax.set_ylabel("k_ESO")
    ax.set_title("NRMSE on the identified plant, best over b0, delay and compensator "
                 "scale\n(before the HFR and robustness checks)", fontsize=8)

    def at(omega, k):
        return (float(np.interp(np.log(omega), np.log(search.omega_cl),
                                np.arange(search.omega_cl.size))),
                float(np.interp(k, search.k_eso, np.arange(search.k_eso.size))))

    ax.plot(*at(*search.checked[0, :2]), "wo", mec="k", ms=8, label="rule")
    ax.plot(*at(*search.chosen), "r*", mec="k", ms=13, label="applied")
    ax.legend(fontsize=7, loc="upper right")
    c = search.checked
    ok = c[:, 5] > 0
    ax2.plot(c[ok, 2], c[ok, 4], "o", color="C0", label="qualified on every plant")
    ax2.plot(c[~ok, 2], c[~ok, 4], "x", color="C7", label="failed HFR or saturation")
    chosen = (np.isclose(c[:, 0], search.chosen[0]) & np.isclose(c[:, 1], search.chosen[1])
              & ok)
    if chosen.any():
        j = int(np.flatnonzero(chosen)[np.argmin(c[chosen, 3])])
        ax2.plot(c[j, 2], c[j, 4], "r*", mec="k", ms=13, label="applied")
    ax2.plot(c[0, 2], c[0, 4], "wo", mec="k", ms=8, label="rule")
    lim = [np.nanmin(c[:, 2:5]), np.nanmax(c[:, 2:5])]
    ax2.plot(lim, lim, "k:", lw=0.8)
    ax2.set_xlabel("NRMSE on the identified plant")
    ax2.set_ylabel("worst NRMSE over the perturbed plants")
    ax2.set_title("tunings checked for robustness", fontsize=9)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.14, top=0.88, wspace=0.25)
    return fig


def _latency_figure(data: ReportData):
    hist = data.latency
    if hist is None:
        return None
    edges = np.asarray(hist.edges_ms)
    lower = np.concatenate(([edges[0] / 1.5], edges))
    upper = np.concatenate((edges, [max(hist.max_ms, 1.5 * edges[-1])]))
    counts = np.asarray(hist.counts, dtype=float)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.bar(lower, counts, width=upper - lower, align="edge", color="C0", edgecolor="k", lw=0.4)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1.0)
    for q, style in ((0.5, "--"), (0.99, "-.")):
        bound = hist.quantile_bound(q)
        ax.axvline(bound, color="C1", ls=style, lw=1, label=f"p{100 * q:g} <= {bound:.3g} ms")
    ax.axvline(hist.max_ms, color="C3", lw=1, label=f"max {hist.max_ms:.3g} ms")
    timeout = data.bridge.get("cmd_timeout")
    if isinstance(timeout, float) and math.isfinite(timeout):
        ax.axvline(1e3 * timeout, color="k", ls=":", lw=1,
                   label=f"cmd_timeout {1e3 * timeout:g} ms (zero current after)")
    ax.set_xlabel("angle frame in -> valve frame out [ms]")
    ax.set_ylabel("control steps")
    ax.set_title("control-step latency through the bridge and the commander (experiments, "
                 f"controller): {hist.total} armed steps", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.16, top=0.9)
    return fig


_BUILDERS = {"ramp": _ramp_figure, "steps": _step_figure, "validation": _validation_figure,
             "search": _search_figure, "latency": _latency_figure}


def _png(fig) -> bytes:
    """`fig` as PNG bytes; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    plt.close(fig)
    return buf.getvalue()


def figures(data: ReportData) -> dict:
    """Name -> PNG bytes of every figure the bag has the data for (`FIGURES` order)."""
    out = {}
    for name in FIGURES:
        fig = _BUILDERS[name](data)
        if fig is not None:
            out[name] = _png(fig)
    return out


def _fmt(value, spec=".4g") -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        return format(float(value), spec) if math.isfinite(float(value)) else str(value)
    return "n/a" if value is None else str(value)


def _table(rows) -> str:
    body = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>"
                   for k, v in rows)
    return f"<table>{body}</table>"


def _identified_rows(data: ReportData) -> list:
    s = data.summary or {}
    rows = []
    d, p, c = (s.get(k) or {} for k in ("deadband", "plant", "controller"))
    se = d.get("se") or {}
    for key, label in (("d_pos", "start half-width +"), ("d_neg", "start half-width -"),
                       ("d_stop_pos", "stop half-width +"), ("d_stop_neg", "stop half-width -")):
        if key in d:
            se_key = key.replace("d_stop_", "stop_").replace("d_", "start_")
            rows.append((f"{label} [V_max]", f"{_fmt(d[key])} ± {_fmt(se.get(se_key), '.2g')}"))
    for key, unit in (("K", "rad/s"), ("tau", "s"), ("theta", "s")):
        if key in p:
            rows.append((f"{key} [{unit}]", f"{_fmt(p[key])} ± {_fmt(p.get(key + '_se'), '.2g')}"))
    for side, line in sorted((d.get("flow_lines") or {}).items()):
        if isinstance(line, dict) and "K" in line:
            rows.append((f"K {side} side, steps' flow line [rad/s]",
                         f"{_fmt(line['K'])} ± {_fmt(line.get('K_se'), '.2g')}"))
    rule = (s.get("search") or {}).get("rule") or {}
    for key in ("order", "b0", "omega_cl", "k_eso", "input_delay"):
        if key in rule:
            rows.append((f"rule: {key}", rule[key]))
    for key in ("order", "b0", "omega_cl", "k_eso", "input_delay", "deadband_pos",
                "deadband_neg", "gain_scale_pos", "gain_scale_neg"):
        if key in c:
            rows.append((f"applied: {key}", c[key]))
    if "search" in s and "deadband_scale" in s["search"]:
        rows.append(("compensator scale (search)", s["search"]["deadband_scale"]))
    v = data.validation or {}
    if "nrmse" in v:
        rows += [(f"validation NRMSE (reported against {NRMSE_MAX})", v["nrmse"]),
                 (f"validation HFR (<= {HFR_MAX})", v.get("hfr")),
                 (f"samples at the valve limit [%] (< {100 * SATURATION_MAX:g})",
                  100 * float(v.get("saturation") or 0.0))]
    elif "error" in v:
        rows.append(("validation", v["error"]))
    return rows


def _search_html(data: ReportData, pngs: dict) -> str:
    search = (data.summary or {}).get("search")
    if not search:
        return "<p>No tuning search ran (the rule's tuning was applied).</p>"
    keys = ("n_candidates", "n_checked", "nrmse_nominal", "nrmse", "nrmse_worst", "hfr",
            "saturation", "rule_nrmse", "deadband_scale", "from_rule", "reason")
    rows = [(k, search[k]) for k in keys if k in search]
    rows += [(f"uncertainty: {k}", v) for k, v in (search.get("uncertainty") or {}).items()]
    image = ""
    if "search" in pngs:
        image = _img(pngs, "search")
    elif data.search is None:
        image = "<p>This bag's tuner recorded no candidates' grid.</p>"
    return (_table(rows) + "<p>NRMSE on the identified plant (nominal) and the worst over its "
            "perturbed copies.</p>" + image)


def _health_html(data: ReportData, pngs: dict) -> str:
    if not data.diagnostics:
        return "<p>The bag holds no /diagnostics.</p>"
    parts = [_img(pngs, "latency") if "latency" in pngs else
             "<p>No control-step latency in this bag's diagnostics.</p>"]
    for name, values in sorted(data.diagnostics.items()):
        shown = sorted((k, v) for k, v in values.items() if k != HISTOGRAM_KEY)  # plotted
        parts.append(f"<h3>{html.escape(name)}</h3>" + _table(shown))
    return "".join(parts)


def _next_steps(data: ReportData) -> list:
    bag = data.path
    steps = [f"ros2 run steertune_ros inspect {bag}", f"ros2 run steertune_ros replay {bag}"]
    if data.verdict.kind in ("validated", "not_validated", "tuned"):
        run_dir = Path(bag) if Path(bag).is_dir() else Path(bag).parent
        params = str(run_dir / "controller.yaml")
        steps.insert(0, "ros2 run steertune_ros controller --ros-args --params-file " + params)
    return steps


def _img(pngs: dict, name: str) -> str:
    b64 = base64.b64encode(pngs[name]).decode("ascii")
    return f'<img alt="{name}" src="data:image/png;base64,{b64}">'


SIMULATED_EPOCH_BEFORE = 946684800.0   # 2000-01-01: earlier log times are simulated time


def _recorded(data: ReportData) -> str:
    """When and how long the bag recorded (a simulated clock starts near zero)."""
    if data.start < SIMULATED_EPOCH_BEFORE:
        return f"{data.duration:.1f} s of simulated time from t = {data.start:.1f} s"
    start = datetime.datetime.fromtimestamp(data.start, datetime.timezone.utc)
    return f"{data.duration:.1f} s from {start:%Y-%m-%d %H:%M:%S} UTC"


def render_html(data: ReportData, pngs: dict | None = None) -> str:
    """The report of `data` as one HTML document (figures embedded, no network)."""
    pngs = figures(data) if pngs is None else pngs
    v = data.verdict
    colour = {"validated": "#1b7f3b", "not_validated": "#b36b00", "tuned": "#1f5f9f"}.get(
        v.kind, "#a61b1b")

    def img(name, what):
        return _img(pngs, name) if name in pngs else f"<p>No {what} in this bag.</p>"

    phases_rows = []
    for name, changes in data.phases.items():
        if changes:
            t, phase, _, reason = changes[-1]
            phases_rows.append((f"{name}: last phase", f"{phase} at {t:.1f} s"
                                + (f" ({reason})" if reason else "")))
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in data.notes)
    warnings = "".join(f"<li>{html.escape(str(w))}</li>"
                       for w in (data.summary or {}).get("warnings") or [])
    made = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    body = f"""
<section id="verdict"><h2>Verdict</h2>
<p class="verdict" style="color:{colour}">{html.escape(v.text)}</p>
{f'<p>{html.escape(v.reason)}</p>' if v.reason else ''}
{_table([("vehicle", data.vehicle), ("bag", data.path), ("recorded", _recorded(data)),
         ("package", f"steertune_ros {__version__}"), ("report made", made), *phases_rows])}
<h3>Next steps</h3><pre>{html.escape(chr(10).join(_next_steps(data)))}</pre>
{f'<h3>Notes</h3><ul>{notes}</ul>' if notes else ''}</section>
<section id="identified"><h2>Identified and chosen</h2>
{_table(_identified_rows(data)) if data.summary else '<p>The tuner reported no result.</p>'}
{f'<h3>Warnings</h3><ul>{warnings}</ul>' if warnings else ''}</section>
<section id="ramp"><h2>Ramps (thesis Figure 3.5)</h2>{img("ramp", "ramp")}</section>
<section id="steps"><h2>Steps (thesis Figure 3.10)</h2>{img("steps", "step")}</section>
<section id="validation"><h2>Validation sweep (thesis Figure 3.12)</h2>
{img("validation", "validation sweep")}</section>
<section id="search"><h2>Tuning search</h2>{_search_html(data, pngs)}</section>
<section id="health"><h2>Health (last /diagnostics)</h2>{_health_html(data, pngs)}</section>
"""
    return _page("steertune_ros run report", body)


_STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
          "table{border-collapse:collapse}th,td{border:1px solid #ccc;padding:2px 8px;"
          "text-align:left;font-size:90%}img{max-width:100%}.verdict{font-size:150%;"
          "font-weight:bold}")


def _page(title: str, body: str) -> str:
    """A whole HTML document: `title` as title and heading, then `body`."""
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>"
            f"<body><h1>{html.escape(title)}</h1>{body}</body></html>\n")


def write_page(page: str, out) -> Path:
    """Write the HTML `page` to `out`, readable by all (0644); return its path."""
    out = Path(out)
    out.write_text(page, encoding="utf-8")
    out.chmod(0o644)
    return out


def write_report(data: ReportData, out) -> Path:
    """Write the HTML report of `data` to `out`; return its path."""
    return write_page(render_html(data), out)


def write_pngs(data: ReportData, directory) -> list:
    """Write each figure of `data` as ``<directory>/<name>.png``; return the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, png in figures(data).items():
        path = directory / f"{name}.png"
        path.write_bytes(png)
        paths.append(path)
    return paths


COMPARED = (("deadband", "d_pos", "start half-width + [V_max]"),
            ("deadband", "d_neg", "start half-width - [V_max]"),
            ("deadband", "d_stop_pos", "stop half-width + [V_max]"),
            ("deadband", "d_stop_neg", "stop half-width - [V_max]"),
            ("plant", "K", "K [rad/s]"), ("plant", "tau", "tau [s]"),
            ("plant", "theta", "theta [s]"),
            ("controller", "omega_cl", "omega_CL [rad/s]"), ("controller", "b0", "b0"),
            ("validation", "nrmse", "validation NRMSE"), ("validation", "hfr", "validation HFR"))
"""Values `render_comparison` sets side by side: (summary section, key, label)."""


def compared_values(data: ReportData) -> dict:
    """Label -> value of each `COMPARED` entry of one run (None where it has none)."""
    out = {}
    for section, key, label in COMPARED:
        source = data.validation if section == "validation" else \
            (data.summary or {}).get(section)
        value = (source or {}).get(key)
        out[label] = float(value) if isinstance(value, (int, float)) and \
            not isinstance(value, bool) else None
    return out


def _comparison_figure(runs: list):
    labels = [label for _, _, label in COMPARED]
    present = [label for label in labels if any(v[label] is not None for _, v in runs)]
    if not present:
        return None
    cols = 3
    rows = int(math.ceil(len(present) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 2.6 * rows), squeeze=False)
    x = np.arange(len(runs))
    for ax, label in zip(axes.flat, present):
        y = [np.nan if v[label] is None else v[label] for _, v in runs]
        ax.plot(x, y, "o-")
        ax.set_title(label, fontsize=9)
        ax.set_xticks(x, [str(i + 1) for i in x])
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(present):]:
        ax.set_visible(False)
    fig.supxlabel("run (in the order given)")
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.93, hspace=0.5, wspace=0.3)
    return fig


def render_comparison(datas: list) -> str:
    """One HTML page setting several runs side by side: a table of the verdicts and
    `COMPARED` values, and one panel per value across the runs (drift over time or between
    vehicles)."""
    runs = [(d, compared_values(d)) for d in datas]
    head = "".join(f"<th>{i + 1}</th>" for i in range(len(runs)))

    def row(name, cells):
        return f"<tr><th>{html.escape(name)}</th>{''.join(f'<td>{c}</td>' for c in cells)}</tr>"

    rows = [row("bag", [html.escape(d.path) for d, _ in runs]),
            row("vehicle", [html.escape(d.vehicle) for d, _ in runs]),
            row("recorded", [html.escape(_recorded(d)) for d, _ in runs]),
            row("verdict", [html.escape(d.verdict.text) for d, _ in runs])]
    for _, _, label in COMPARED:
        rows.append(row(label, [html.escape(_fmt(v[label])) for _, v in runs]))
    fig = _comparison_figure(runs)
    image = "" if fig is None else _img({"comparison": _png(fig)}, "comparison")
    return _page("steertune_ros runs compared",
                 f"<section id=\"table\"><table><tr><th></th>{head}</tr>{''.join(rows)}"
                 f"</table></section><section id=\"drift\">{image}</section>")
