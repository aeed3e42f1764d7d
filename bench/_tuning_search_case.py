"""One case of ``bench_tuning_search.py``, in a process of its own against a source tree.

    python bench/_tuning_search_case.py identify CASE
    python bench/_tuning_search_case.py search TREE INPUTS REPEATS

``identify`` identifies the case's plant with this project's pipeline, as the tuner does, and
prints one JSON line: the arguments the tuner passes to the tuning search (identified plant,
rule's tuning, ESO delay, window, uncertainty, gain scales). CASE is ``bag:PATH`` (a recorded
run's ramp and step data) or ``plant:PATH`` (a vehicle config, whose experiments are simulated
offline with seed 0). ``search`` imports ``steertune_ros`` from TREE (this project, or the
baseline revision exported by the bench), runs its `search_tuning` on those arguments (the
JSON line in the file INPUTS) REPEATS times with its default `SearchConfig`, and prints one
JSON line: the wall time of each search and what it selected. So both trees search the same
identified plant, whatever their identification; only the public API both share is used.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path


def identify(case: str) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from steertune_ros.core import pipeline
    from steertune_ros.core.experiments import records_from_array
    from steertune_ros.core.tuning_search import SearchConfig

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
    inputs = {}

    def capture(model, rule, **kwargs):
        inputs.update(model=dataclasses.asdict(model), rule=dataclasses.asdict(rule),
                      delay_samples=kwargs["delay_samples"], g=kwargs["g"],
                      uncertainty=dataclasses.asdict(kwargs["uncertainty"]),
                      gain_scales=list(kwargs.get("gain_scales", (1.0, 1.0))))
        raise _Captured

    try:
        pipeline.tune(deadband, plant, Ts=Ts, search=SearchConfig(), search_runner=capture)
    except _Captured:
        pass
    return inputs


class _Captured(Exception):
    """The search's arguments are recorded: the search itself runs in ``search``."""


def search(tree: str, inputs: dict, repeats: int) -> dict:
    sys.path.insert(0, tree)
    from steertune_ros.core.plant import PlantConfig
    from steertune_ros.core.tuning_rule import AdrcTuning
    from steertune_ros.core.tuning_search import Uncertainty, search_tuning

    model = PlantConfig(**inputs["model"])
    rule = AdrcTuning(**inputs["rule"])
    kwargs = dict(delay_samples=inputs["delay_samples"], g=inputs["g"],
                  uncertainty=Uncertainty(**inputs["uncertainty"]),
                  gain_scales=tuple(inputs["gain_scales"]))
    seconds, results = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        results.append(search_tuning(model, rule, **kwargs))
        seconds.append(time.perf_counter() - t0)
    last = results[-1]
    t = last.tuning
    return {"seconds": seconds,
            "tuning": [t.order, t.b0, t.omega_cl, t.k_eso, t.input_delay, last.deadband_scale],
            "nrmse": last.nrmse, "from_rule": last.from_rule,
            "n_candidates": last.n_candidates,
            "same_every_time": all(r.tuning == t and r.nrmse == last.nrmse for r in results)}


def main() -> int:
    if sys.argv[1] == "identify":
        print(json.dumps(identify(sys.argv[2])))
    else:
        with open(sys.argv[3]) as f:
            inputs = json.load(f)
        print(json.dumps(search(sys.argv[2], inputs, int(sys.argv[4]))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
