"""Control-step latency: a fixed-bin histogram the CAN bridge fills and /diagnostics carries.

The bridge measures, on the monotonic wall clock, the time from handling an angle frame that
arrives while a commander holds the valve to sending the valve frame that answers it (the
command's stamp names the sample): the whole in-process control step (bridge ->
``/steering/angle`` -> commander -> ``/steering/valve_cmd`` -> bridge), without the bus. A
sample that arrives with nobody armed is not a control step (in lockstep simulation the
simulated world may wait on it for a whole tuning search) and is not counted. Bins are fixed
(`EDGES_MS`), so memory is constant however long the run, and the histogram travels as one
diagnostic value (`LatencyHistogram.encode`) that `decode` reads back from a bag, refusing
anything that is not one (bags are untrusted input).
"""

from __future__ import annotations

import bisect
import math

__all__ = ["EDGES_MS", "HISTOGRAM_KEY", "LatencyHistogram", "decode"]

EDGES_MS = (0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0,
            30.0, 50.0, 70.0, 100.0, 150.0, 200.0, 300.0, 500.0, 700.0, 1000.0)
"""Upper bin edges [ms] (a 1-1.5-2-3-5-7 series); a last bin holds everything above."""

HISTOGRAM_KEY = "latency_histogram_ms"
"""Diagnostic key of the encoded histogram (`LatencyHistogram.encode`)."""

MAX_BINS = 256  # a recorded histogram with more bins than this is not one the bridge wrote


class LatencyHistogram:
    """Counts of latencies per bin of `EDGES_MS` (the last bin: above the last edge)."""

    def __init__(self, edges_ms=EDGES_MS, counts=None, max_ms: float = 0.0):
        self.edges_ms = tuple(float(e) for e in edges_ms)
        self.counts = [0] * (len(self.edges_ms) + 1) if counts is None else list(counts)
        self.max_ms = float(max_ms)

    @property
    def total(self) -> int:
        """Number of latencies counted."""
        return sum(self.counts)

    def add(self, seconds: float) -> None:
        """Count one latency of `seconds` (a negative or non-finite value is not a latency
        and is ignored)."""
        ms = seconds * 1e3
        if not (ms >= 0.0 and math.isfinite(ms)):
            return
        self.counts[bisect.bisect_left(self.edges_ms, ms)] += 1   # first edge >= ms
        self.max_ms = max(self.max_ms, ms)

    def quantile_bound(self, q: float) -> float:
        """Upper edge of the bin holding the `q` quantile [ms]: the q-quantile is at most this
        (the largest latency seen where that bin is the last); NaN while empty."""
        total = self.total
        if total == 0:
            return math.nan
        rank = max(1, math.ceil(q * total))
        running = 0
        for i, count in enumerate(self.counts):
            running += count
            if running >= rank:
                return self.edges_ms[i] if i < len(self.edges_ms) else self.max_ms
        return self.max_ms

    def diagnostic_values(self) -> dict:
        """Key -> string of the histogram for a DiagnosticStatus."""
        return {HISTOGRAM_KEY: self.encode(), "latency_samples": str(self.total),
                "latency_p50_ms_at_most": f"{self.quantile_bound(0.5):.4g}",
                "latency_p99_ms_at_most": f"{self.quantile_bound(0.99):.4g}",
                "latency_max_ms": f"{self.max_ms:.4g}"}

    def encode(self) -> str:
        """``"edge:count ... inf:count max:value"``, edges in ms."""
        bins = [f"{e:g}:{c}" for e, c in zip(self.edges_ms, self.counts)]
        return " ".join([*bins, f"inf:{self.counts[-1]}", f"max:{self.max_ms:.6g}"])


def decode(text: str) -> LatencyHistogram:
    """The histogram `LatencyHistogram.encode` wrote.

    Raises
    ------
    ValueError
        `text` is not such a histogram (one line saying what is wrong).
    """
    if not isinstance(text, str):
        raise ValueError("the latency histogram is not text")
    fields = text.split()
    if not 2 <= len(fields) <= MAX_BINS + 2:
        raise ValueError(f"the latency histogram has {len(fields)} fields")
    pairs = []
    for item in fields:
        key, sep, value = item.partition(":")
        if not sep:
            raise ValueError("a latency histogram field is not 'edge:count'")
        pairs.append((key, value))
    if pairs[-1][0] != "max" or pairs[-2][0] != "inf":
        raise ValueError("the latency histogram does not end with its overflow bin and maximum")
    try:
        edges = [float(k) for k, _ in pairs[:-2]]
        counts = [int(v) for _, v in pairs[:-1]]
        max_ms = float(pairs[-1][1])
    except ValueError:
        raise ValueError("the latency histogram holds a field that is not a number") from None
    if not all(math.isfinite(e) and e > 0 for e in edges) or \
            any(b <= a for a, b in zip(edges, edges[1:])):
        raise ValueError("the latency histogram's edges are not positive and increasing")
    if any(c < 0 for c in counts) or not (math.isfinite(max_ms) and max_ms >= 0):
        raise ValueError("the latency histogram has a negative count or maximum")
    return LatencyHistogram(edges, counts, max_ms)
