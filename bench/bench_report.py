"""Time to make a run report from a bag, against reading the same bag once.

Run: ``python bench/bench_report.py [BAG ...] [--repeats 5]`` (default: the golden bags).
Prints, per bag, the median wall time of `load_report_data` (reading and decoding what the
report needs), of `render_html` (the figures and the page), and the sum, each also as a ratio
to the baseline measured in the same run: one pass decoding every message of the bag
(`BagReader.decoded`). Not part of the test suite.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.bag.reader import BagReader  # noqa: E402
from steertune_ros.report.data import load_report_data  # noqa: E402
from steertune_ros.report.render import render_html  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "test" / "data"


def _median(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bags", nargs="*", type=Path)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    bags = args.bags or sorted(p for p in DATA.iterdir() if (p / "metadata.yaml").is_file())
    render_html(load_report_data(bags[0]))          # imports and matplotlib's first figure
    print("| bag | recorded [s] | decode all (baseline) [s] | load [s] | render [s] | "
          "report [s] | report / baseline |\n|---|---|---|---|---|---|---|")
    for bag in bags:
        def decode_all(bag=bag):
            for _ in BagReader(bag).decoded():
                pass
        base = _median(decode_all, args.repeats)
        data = load_report_data(bag)
        load = _median(lambda: load_report_data(bag), args.repeats)
        render = _median(lambda: render_html(data), args.repeats)
        print(f"| {bag.name} | {data.duration:.0f} | {base:.2f} | {load:.2f} | {render:.2f} | "
              f"{load + render:.2f} | {(load + render) / base:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
