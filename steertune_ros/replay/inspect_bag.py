"""``ros2 run steertune_ros inspect BAG``: what a recorded run holds, and whether it replays.

With ``--report`` it writes the run report instead (`steertune_ros.report`), with
``--compare BAG BAG...`` several runs side by side.

Prints the topics with types and counts, the duration, the experiment phases (from the
experiments' ``~/status``: when each phase began, in which direction), the tuner's results, the
validation score if the run had one, and whether the bag meets the replay contract. Works
without ROS (mcap_ros2 decodes the messages). Exit status 0, or 2 for a bag that cannot be
read or whose recorded YAML does not have the structure the nodes write (one line on stderr
says why).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..bag.reader import BagReader, load_yaml
from ..bag.writer import BagError
from ..cli import DATA, OK, USAGE, ArgumentParser
from ..topics import TUNER_SUMMARY_TOPIC, VALIDATION_TOPIC
from .recording import (EXPERIMENTS, ReplayError, check_summary, check_validation,
                        load_recording)

__all__ = ["inspect_bag", "phases", "last_message", "default_report_path", "main"]


def _direction(text: str, topic: str) -> int:
    """The sign of a status ``direction`` value: -1, 0 or +1."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise BagError(f"{topic}: a direction is not a finite number", "invalid")
    return (value > 0) - (value < 0)


def _number(value, spec: str) -> str:
    """`value` formatted with `spec` if it is a number, else as it is."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return format(float(value), spec)
    return "missing" if value is None else str(value)


def phases(reader: BagReader, name: str) -> list[tuple[float, str, int, str]]:
    """Phase changes of experiment `name`: (log time [s], phase, direction, reason)."""
    topic = f"/{name}/status"
    if topic not in reader.topics:
        return []
    out = []
    last = None
    for bag_msg, msg in reader.decoded(topic):
        values = {kv.key: kv.value for kv in msg.values}
        key = (values.get("phase", msg.message), _direction(values.get("direction", "0"), topic))
        if key != last:
            out.append((bag_msg.log_time_ns * 1e-9, key[0], key[1], values.get("reason", "")))
            last = key
    return out


def last_message(reader: BagReader, topic: str):
    """``(log time [s], decoded message)`` of the last message on `topic`, or
    ``(None, None)``."""
    if topic not in reader.topics:
        return None, None
    last = (None, None)
    for bag_msg, msg in reader.decoded(topic):
        last = (bag_msg.log_time_ns * 1e-9, msg)
    return last


def _last_yaml(reader: BagReader, topic: str):
    """The YAML of the last message on `topic` (None if it has none)."""
    _, msg = last_message(reader, topic)
    return load_yaml(msg.data, topic) if msg is not None else None


def inspect_bag(path, *, recover: bool = False) -> str:
    """Return the summary text of the bag at `path`.

    Raises
    ------
    BagError
        The bag cannot be read, or its tuner summary, validation result or experiment status
        does not have the structure the nodes write (reason ``"invalid"``).
    """
    reader = BagReader(path, recover=recover)
    lines = [f"bag: {path}{'  (damaged: recovered part only)' if reader.recovered else ''}",
             f"duration: {reader.duration * 1e-9:.3f} s, messages: {reader.message_count}",
             "topics:"]
    counts = reader.message_counts
    for topic, type_name in sorted(reader.topics.items()):
        lines.append(f"  {topic:32s} {type_name:38s} {counts.get(topic, 0):8d}")
    for name in EXPERIMENTS:
        changes = phases(reader, name)
        if not changes:
            continue
        lines.append(f"{name} phases:")
        for t, phase, direction, reason in changes:
            sign = {1: "+", -1: "-"}.get(direction, " ")
            lines.append(f"  {t:9.3f} s  {phase:12s} {sign}  {reason}".rstrip())
    summary = _last_yaml(reader, TUNER_SUMMARY_TOPIC)
    if summary is not None:
        try:
            summary = check_summary(summary)
        except ReplayError as exc:
            raise BagError(str(exc), "invalid") from None
        reason = summary.get("reason")
        lines.append(f"tuner: {summary.get('status')}{f' ({reason})' if reason else ''}")
        d, p, c = (summary.get(k) or {} for k in ("deadband", "plant", "controller"))
        if d:
            lines.append(f"  deadband: d+ {_number(d.get('d_pos'), '.4f')}  d- "
                         f"{_number(d.get('d_neg'), '.4f')} of V_max" +
                         (f"  (stop: d+ {_number(d.get('d_stop_pos'), '.4f')}  d- "
                          f"{_number(d.get('d_stop_neg'), '.4f')})"
                          if "d_stop_pos" in d else ""))
        if p:
            lines.append(f"  plant: K {_number(p.get('K'), '.4f')}  tau "
                         f"{_number(p.get('tau'), '.4f')} s  theta "
                         f"{_number(p.get('theta'), '.3f')} s")
        if c:
            lines.append("  controller: " + "  ".join(
                f"{k} {v:.6g}" if isinstance(v, float) else f"{k} {v}" for k, v in c.items()))
    validation = _last_yaml(reader, VALIDATION_TOPIC)
    if validation is not None:
        try:
            check_validation(validation)
        except ReplayError as exc:
            raise BagError(str(exc), "invalid") from None
        if "nrmse" in validation:
            lines.append(f"validation: NRMSE {_number(validation['nrmse'], '.3f')}  HFR "
                         f"{_number(validation.get('hfr'), '.4f')}  at valve limit "
                         f"{_number(100 * float(validation.get('saturation') or 0.0), '.1f')}%")
    try:
        rec = load_recording(path, recover=recover)
        lines.append(f"replayable: yes ({len(rec.frames)} angle frames over "
                     f"{rec.duration:.1f} s, experiments "
                     f"{', '.join(f'{e.name} at {e.start:.2f} s' for e in rec.experiments)})")
    except ReplayError as exc:
        if exc.invalid:
            raise BagError(str(exc), "invalid") from None
        lines.append(f"replayable: no: {exc}")
    return "\n".join(lines)


def default_report_path(bag, fmt: str) -> Path:
    """Where ``inspect --report`` writes by default: into a bag directory (the run
    directory), or beside a bare ``.mcap`` file."""
    bag = Path(bag)
    if bag.is_dir():
        return bag / ("report.html" if fmt == "html" else "report_figures")
    return bag.with_name(bag.stem + (".report.html" if fmt == "html" else "_report_figures"))


def _report(args) -> int:
    from ..report.data import load_report_data
    from ..report.render import write_pngs, write_report
    data = load_report_data(args.bag, recover=args.recover)
    out = Path(args.output) if args.output else default_report_path(args.bag, args.format)
    try:
        if args.format == "png":
            paths = write_pngs(data, out)
            print("\n".join(str(p) for p in paths) or f"{args.bag}: no figure to write")
        else:
            print(write_report(data, out))
    except OSError as exc:
        print(f"inspect: cannot write the report: {exc.strerror or exc} ({out})",
              file=sys.stderr)
        return USAGE
    return OK


def _compare(args) -> int:
    from ..report.data import load_report_data
    from ..report.render import render_comparison, write_page
    page = render_comparison([load_report_data(bag, recover=args.recover) for bag in args.bag])
    out = Path(args.output or "comparison.html")
    try:
        write_page(page, out)
    except OSError as exc:
        print(f"inspect: cannot write the comparison: {exc.strerror or exc} ({out})",
              file=sys.stderr)
        return USAGE
    print(out)
    return OK


def main(argv=None) -> int:
    """``inspect BAG [--recover] [--report [-o OUT] [--format html|png]]`` or ``inspect
    --compare BAG BAG... [-o OUT]``: exit status 0, `cli.USAGE` (bad flag, unwritable output)
    or `cli.DATA` (unreadable bag)."""
    parser = ArgumentParser(prog="inspect", description="Summarise a steertune bag.")
    parser.add_argument("bag", nargs="+", help="bag directory or .mcap file (several with "
                        "--compare)")
    parser.add_argument("--recover", action="store_true",
                        help="read a damaged or truncated bag up to its last complete chunk")
    parser.add_argument("--report", action="store_true",
                        help="write the run report (HTML with embedded figures) instead")
    parser.add_argument("-o", "--output", help="report file (html) or directory (png); "
                        "default: report.html in the bag directory")
    parser.add_argument("--format", choices=("html", "png"), default="html",
                        help="one self-contained HTML file, or the figures as PNG files")
    parser.add_argument("--compare", action="store_true",
                        help="set several runs side by side in one HTML page (default "
                        "comparison.html)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if not args.compare and len(args.bag) != 1:
        parser.error("one bag, or several with --compare")
    try:
        if args.compare:
            return _compare(args)
        args.bag = args.bag[0]
        if args.report:
            return _report(args)
        print(inspect_bag(args.bag, recover=args.recover))
    except BagError as exc:
        damaged = getattr(exc, "reason", "") in ("truncated", "corrupt") and not args.recover
        print(f"inspect: {exc}{'; try --recover' if damaged else ''}", file=sys.stderr)
        return DATA
    return OK


if __name__ == "__main__":
    sys.exit(main())
