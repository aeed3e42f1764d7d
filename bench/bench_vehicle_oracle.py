"""The node stack against the oracle of the built-in simulated vehicle.

Run from the project root (the autotune runs start rclpy: a private network namespace)::

    tools/netns-exec env PYTHONPATH=. .venv/bin/python bench/bench_vehicle_oracle.py

``bench_delay_oracle.py`` measures the pipeline (core, no ROS) on the 4.5.2 plant, which has no
hysteresis. This runs the same comparison through the whole node stack on the built-in vehicle
(``config/sim_vehicle.yaml``: the 4.5.2 plant with a start/stop hysteresis, 0.54 start and 0.50
stop half-width):

1. The plain oracle of that vehicle: the exhaustive thesis-family grid of
   ``bench_delay_oracle.oracle_grid`` (order, b0, omega_CL, k_ESO, one symmetric deadband
   estimate; no ESO input delay), true plant known, HFR <= 0.01 and < 2 % saturation, on the
   200 s thesis sweep, for several noise seeds (the oracle picks its best tuning on one noise
   realisation, so its value moves with the seed).
2. ``autotune --seed S --validation-duration 200`` for each seed: ramp, steps, tuner (rule and
   search), controller, all as ROS nodes over a virtual CAN bus in lockstep; the validation
   sweep's NRMSE, HFR and saturation come from the controller node's report in the run's
   ``autotune_summary.yaml``. The validation runs after the experiments on the same simulated
   vehicle, so its noise is not the oracle's realisation of the same seed; the ratio is
   therefore also quoted against the median oracle over the seeds.

Prints a table; not part of the test suite.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'bench'))

from bench_delay_oracle import plain_oracle, verdict  # noqa: E402
from steertune_ros.config_paths import config_file  # noqa: E402
from steertune_ros.core.reference import sine_sweep  # noqa: E402
from steertune_ros.nodes.sim_vehicle import load_plant_config  # noqa: E402

DURATION = 200.0


def autotune_run(seed: int, out: Path) -> dict:
    """Run the node stack against the built-in vehicle; return its summary."""
    name = f'vehicle_seed{seed}'
    cmd = [sys.executable, '-m', 'steertune_ros.autotune', '--seed', str(seed),
           '--validation-duration', f'{DURATION:g}', '--output-dir', str(out),
           '--bag-name', name, '--quiet']
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f'autotune --seed {seed} failed ({proc.returncode}):\n'
                           f'{proc.stderr[-2000:]}')
    return yaml.safe_load((out / name / 'autotune_summary.yaml').read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cfg = load_plant_config(str(config_file('sim_vehicle.yaml')))
    _, r = sine_sweep(cfg.Ts, duration=DURATION)
    print(f'built-in vehicle: K {cfg.K}, tau {cfg.tau} s, delay {cfg.delay} s, start '
          f'{cfg.d_pos}/{cfg.d_neg}, stop half-widths {cfg.d_stop_pos}/{cfg.d_stop_neg} V_max, '
          f'noise {cfg.noise_sigma} rad; {DURATION:g} s thesis sweep')
    oracles = {}
    print(f"{'seed':>4s} {'oracle N':>8s} {'b0':>7s} {'w_CL':>6s} {'k':>4s} {'d_hat':>6s} "
          f"{'NRMSE':>7s} {'HFR':>7s} {'sat%':>5s}")
    for seed in args.seeds:
        _, row, nr, hf, sat = plain_oracle(cfg, r, seed)
        oracles[seed] = nr
        print(f'{seed:4d} {int(row[0]):8d} {row[1]:7.4f} {row[2]:6.3f} {row[3]:4g} '
              f'{row[5]:6.4f} {nr:7.4f} {hf:7.4f} {100 * sat:5.2f}')
    median = statistics.median(oracles.values())
    print(f'plain oracle median {median:.4f}')
    print(f"{'seed':>4s} {'theta^':>6s} {'tau^':>6s} {'b0':>6s} {'w_CL':>6s} {'k':>4s} "
          f"{'n':>3s} {'d_comp':>6s} {'d_stop':>6s} {'NRMSE':>7s} {'HFR':>7s} {'sat%':>5s} "
          f"{'/oracle':>7s} {'/median':>7s}  verdict")
    ratios = []
    with tempfile.TemporaryDirectory(prefix='steertune-bench-') as tmp:
        for seed in args.seeds:
            s = autotune_run(seed, Path(tmp))
            p, c, v = s['tuning']['plant'], s['tuning']['controller'], s['validation']
            ratios.append(v['nrmse'] / median)
            print(f"{seed:4d} {p['theta']:6.3f} {p['tau']:6.3f} {c['b0']:6.3f} "
                  f"{c['omega_cl']:6.3f} {c['k_eso']:4g} {c['input_delay']:3d} "
                  f"{c['deadband_pos']:6.4f} {c['deadband_stop_pos']:6.4f} {v['nrmse']:7.4f} "
                  f"{v['hfr']:7.4f} {100 * v['saturation']:5.2f} "
                  f"{v['nrmse'] / oracles[seed]:7.3f} {v['nrmse'] / median:7.3f}  "
                  f"{verdict(v['nrmse'], v['hfr'], v['saturation'])}")
    print(f'node stack NRMSE / median plain oracle: median {statistics.median(ratios):.3f}, '
          f'worst {max(ratios):.3f}; total {time.perf_counter() - t0:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
