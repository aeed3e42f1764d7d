"""``ros2 run steertune_ros inspect BAG``: what a recorded run holds, and whether it replays.

Prints the topics with types and counts, the duration, the experiment phases (from the
experiments' ``~/status``: when each phase began, in which direction), the tuner's results, the
validation score if the run had one, and whether the bag meets the replay contract. Works
without ROS (mcap_ros2 decodes the messages). Exit status 0, or 2 for an unreadable bag.
"""

from __future__ import annotations

import argparse
import sys

import yaml

from ..bag.reader import BagReader
from ..bag.writer import BagError
from ..topics import TUNER_SUMMARY_TOPIC, VALIDATION_TOPIC
from .recording import EXPERIMENTS, ReplayError, load_recording

__all__ = ["inspect_bag", "phases", "main"]



def phases(reader: BagReader, name: str) -> list[tuple[float, str, int, str]]:
    """Phase changes of experiment `name`: (log time [s], phase, direction, reason)."""
    topic = f"/{name}/status"
    if topic not in reader.topics:
        return []
    out = []
    last = None
    for bag_msg, msg in reader.decoded(topic):
        values = {kv.key: kv.value for kv in msg.values}
        key = (values.get("phase", msg.message), int(float(values.get("direction", 0))))
        if key != last:
            out.append((bag_msg.log_time_ns * 1e-9, key[0], key[1], values.get("reason", "")))
            last = key
    return out


def _last_yaml(reader: BagReader, topic: str):
    if topic not in reader.topics:
        return None
    last = None
    for _, msg in reader.decoded(topic):
        last = msg.data
    try:
        return yaml.safe_load(last) if last is not None else None
    except yaml.YAMLError:
        return None


def inspect_bag(path, *, recover: bool = False) -> str:
    """Return the summary text of the bag at `path` (raises BagError if unreadable)."""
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
    if isinstance(summary, dict):
        lines.append(f"tuner: {summary.get('status')}"
                     f"{' (' + summary['reason'] + ')' if summary.get('reason') else ''}")
        d, p, c = (summary.get(k) or {} for k in ("deadband", "plant", "controller"))
        if d:
            lines.append(f"  deadband: d+ {d.get('d_pos', float('nan')):.4f}  d- "
                         f"{d.get('d_neg', float('nan')):.4f} of V_max" +
                         (f"  (stop: d+ {d['d_stop_pos']:.4f}  d- {d['d_stop_neg']:.4f})"
                          if "d_stop_pos" in d else ""))
        if p:
            lines.append(f"  plant: K {p['K']:.4f}  tau {p['tau']:.4f} s  theta "
                         f"{p['theta']:.3f} s")
        if c:
            lines.append("  controller: " + "  ".join(
                f"{k} {v:.6g}" if isinstance(v, float) else f"{k} {v}" for k, v in c.items()))
    validation = _last_yaml(reader, VALIDATION_TOPIC)
    if isinstance(validation, dict) and "nrmse" in validation:
        lines.append(f"validation: NRMSE {validation['nrmse']:.3f}  HFR "
                     f"{validation['hfr']:.4f}  at valve limit "
                     f"{100 * validation.get('saturation', 0.0):.1f}%")
    try:
        rec = load_recording(path, recover=recover)
        lines.append(f"replayable: yes ({len(rec.frames)} angle frames over "
                     f"{rec.duration:.1f} s, experiments "
                     f"{', '.join(f'{e.name} at {e.start:.2f} s' for e in rec.experiments)})")
    except ReplayError as exc:
        lines.append(f"replayable: no: {exc}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="inspect", description="Summarise a steertune bag.")
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("--recover", action="store_true",
                        help="read a damaged or truncated bag up to its last complete chunk")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        print(inspect_bag(args.bag, recover=args.recover))
    except BagError as exc:
        print(f"inspect: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
