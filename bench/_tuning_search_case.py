"""One case of ``bench_tuning_search.py``, run in a process of its own against a source tree.

    python bench/_tuning_search_case.py TREE CASE REPEATS

imports ``steertune_ros`` from TREE (this project, or the baseline revision exported by the
bench), identifies the case's plant as the tuner does, then runs the tuning search REPEATS
times and prints one JSON line: the wall time of each search and what it selected. CASE is
``bag:PATH`` (a recorded run's ramp and step data) or ``plant:PATH`` (a vehicle config, whose
experiments are simulated offline with seed 0). Only the public API that both trees share is
used.
"""

from __future__ import annotations

import json
import sys
import time


def main() -> int:
    tree, case, repeats = sys.argv[1], sys.argv[2], int(sys.argv[3])
    sys.path.insert(0, tree)
    from steertune_ros.core import pipeline
    from steertune_ros.core.experiments import records_from_array
    from steertune_ros.core.tuning_search import SearchConfig, search_tuning

    kind, path = case.split(":", 1)
    if kind == "bag":
        from steertune_ros.replay.recording import load_recording
        recording = load_recording(path)
        ramp, step = (records_from_array(recording.experiment(name).data)
                      for name in ("ramp_experiment", "step_experiment"))
        deadband, plant = pipeline.identify_standstill(ramp, step)
        Ts = 0.01
    else:
        from steertune_ros.nodes.sim_vehicle import load_plant_config
        config = load_plant_config(path)
        deadband, plant = pipeline.identify_standstill_offline(config, seed=0)
        Ts = config.Ts
    seconds, results = [], []

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        result = search_tuning(*args, **kwargs)
        seconds.append(time.perf_counter() - t0)
        results.append(result)
        return result

    for _ in range(repeats):
        pipeline.tune(deadband, plant, Ts=Ts, search=SearchConfig(), search_runner=timed)
    last = results[-1]
    t = last.tuning
    print(json.dumps({
        "seconds": seconds,
        "tuning": [t.order, t.b0, t.omega_cl, t.k_eso, t.input_delay, last.deadband_scale],
        "nrmse": last.nrmse, "from_rule": last.from_rule, "n_candidates": last.n_candidates,
        "same_every_time": all(r.tuning == t and r.nrmse == last.nrmse for r in results)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
