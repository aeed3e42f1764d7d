"""Suite-wide test settings.

Property tests are derandomised: Hypothesis seeds its generator from each test, so every run
(CI or a developer's) draws the same examples, and a failure reproduces on the next run instead
of turning up once and vanishing. No example database (nothing carried between runs) and no
per-example deadline (a timing limit on a loaded 2-core VM would make results depend on the
machine; speed belongs to bench/).
"""

from hypothesis import settings

settings.register_profile("steertune", derandomize=True, database=None, deadline=None)
settings.load_profile("steertune")
