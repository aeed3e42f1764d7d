"""The tuning search against a baseline revision of it, in the same run, at equal results.

Run from the project root: ``python bench/bench_tuning_search.py [--repeats N] [--baseline REV]``
(needs git: the baseline is exported from this repository). Prints a table; not a test.

For each case this tree identifies the plant as the tuner does (the four golden bags' recorded
experiments; the built-in simulated vehicle and two other vehicle configs, simulated offline),
and on the arguments the tuner would pass, `search_tuning` runs `--repeats` times in a fresh
process, once from this tree and once from the baseline tree (default `BASELINE`: the search
before its compiled engine, the numpy loop over all candidates in lockstep). Each column is a
median over the calls after the first (the first call of a process also loads the compiled loop
from numba's cache); the first calls are listed separately, and one more process with an empty
numba cache measures the compile that only the first run on a computer pays. A case passes when
both trees select the same tuning, or NRMSE within 0.5 %.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
WORKER = Path(__file__).with_name("_tuning_search_case.py")
BASELINE = "fea80fd"
"""The revision measured against: the vectorised numpy search."""
NRMSE_TOLERANCE = 0.005

# Vehicle configs besides the built-in one (normalised valve): a fast valve with little delay,
# and a slow one with a long delay, direction-dependent gain and wide hysteresis.
OTHER_VEHICLES = {
    "fast, short delay": dict(K=0.3, tau=0.05, delay=0.04, d_pos=0.3, d_neg=0.32,
                              noise_sigma=0.001),
    "slow, long delay": dict(K=0.09, K_neg=0.075, tau=0.2, delay=0.25, d_pos=0.6, d_neg=0.55,
                             d_stop_pos=0.5, d_stop_neg=0.47, noise_sigma=0.003),
}


def export(revision: str, into: Path) -> Path:
    """Extract ``steertune_ros`` at `revision` of this repository into `into`."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", revision,
                          "steertune_ros"], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as archive:
        archive.extractall(into, filter="data")
    return into


def worker(*args, env=None) -> dict:
    """Run the case worker in a fresh process; its JSON line."""
    out = subprocess.run([sys.executable, str(WORKER), *map(str, args)], capture_output=True,
                         text=True, env=env, cwd=ROOT)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, args))}: "
                           f"{out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def search_inputs(case: str, index: int, scratch: Path) -> Path:
    """The case identified by this tree: the file holding the search's arguments."""
    path = scratch / f"inputs_{index}.json"
    path.write_text(json.dumps(worker("identify", case)))
    return path


def cases(scratch: Path) -> dict:
    found = {f"bag {p.name}": f"bag:{p}" for p in sorted((ROOT / "test" / "data").glob(
        "golden_*")) if p.is_dir()}
    found["vehicle sim_vehicle.yaml"] = f"plant:{ROOT / 'config' / 'sim_vehicle.yaml'}"
    for name, plant in OTHER_VEHICLES.items():
        path = scratch / f"{name.replace(' ', '_').replace(',', '')}.yaml"
        path.write_text(yaml.safe_dump({"plant": plant}))
        found[f"vehicle {name}"] = f"plant:{path}"
    return found


def later(seconds: list) -> float:
    """Median of the calls after the first (the first alone if there is one call)."""
    return statistics.median(seconds[1:] or seconds)


def same(a: dict, b: dict) -> tuple:
    """(identical tuning, relative NRMSE difference)."""
    rel = abs(a["nrmse"] - b["nrmse"]) / b["nrmse"] if b["nrmse"] else 0.0
    return a["tuning"] == b["tuning"], rel


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="searches per case and tree")
    ap.add_argument("--baseline", default=BASELINE, help="git revision to compare against")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be >= 1")
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        try:
            baseline = export(a.baseline, scratch / "baseline")
        except (OSError, subprocess.CalledProcessError) as exc:
            print(f"bench_tuning_search: cannot export {a.baseline}: {exc}", file=sys.stderr)
            return 1
        print(f"tuning search: this tree against {a.baseline}, {a.repeats} searches per case "
              f"and tree ({os.cpu_count()} CPUs, load "
              f"{'/'.join(f'{v:.2f}' for v in os.getloadavg())})")
        print(f"{'case':<28} {'base s':>7} {'this s':>7} {'ratio':>6} {'1st base':>8} "
              f"{'1st this':>8} {'tuning':>9} {'NRMSE diff':>10}")
        ratios, ok = [], True
        inputs = {}
        for index, (name, case) in enumerate(cases(scratch).items()):
            inputs[name] = search_inputs(case, index, scratch)
            old = worker("search", baseline, inputs[name], a.repeats)
            new = worker("search", ROOT, inputs[name], a.repeats)
            identical, rel = same(new, old)
            passed = (identical or rel <= NRMSE_TOLERANCE) and new["same_every_time"]
            ok &= passed
            ratio = later(old["seconds"]) / later(new["seconds"])
            ratios.append(ratio)
            print(f"{name:<28} {later(old['seconds']):7.2f} {later(new['seconds']):7.2f} "
                  f"{ratio:5.1f}x {old['seconds'][0]:8.2f} {new['seconds'][0]:8.2f} "
                  f"{'same' if identical else 'DIFFERS':>9} {100 * rel:9.3f}%"
                  f"{'' if passed else '  FAIL'}")
        env = {**os.environ, "NUMBA_CACHE_DIR": str(scratch / "empty_numba_cache")}
        cold = worker("search", ROOT, inputs["vehicle sim_vehicle.yaml"], 1, env=env)
        print(f"median ratio {statistics.median(ratios):.1f}x (range {min(ratios):.1f}x to "
              f"{max(ratios):.1f}x); first search with an empty numba cache (compiles the loop "
              f"once per computer): {cold['seconds'][0]:.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
