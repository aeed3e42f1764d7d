"""Suite-wide test settings.

Property tests are derandomised: Hypothesis seeds its generator from each test, so every run
(CI or a developer's) draws the same examples, and a failure reproduces on the next run instead
of turning up once and vanishing. No example database (nothing carried between runs) and no
per-example deadline (a timing limit on a loaded 2-core VM would make results depend on the
machine; speed belongs to bench/).

``make test`` runs the suite in parallel workers (pytest-xdist, one file per worker at a time:
module fixtures such as a shared autotune run are built once). Each worker is a ROS domain of
its own, so the nodes of two tests never discover each other; the processes a test starts
inherit it.
"""

import os

from hypothesis import settings

_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
if _WORKER.startswith("gw"):
    os.environ["ROS_DOMAIN_ID"] = str(1 + int(_WORKER[2:]))

settings.register_profile("steertune", derandomize=True, database=None, deadline=None)
settings.load_profile("steertune")
