"""Robust closed-loop tuning search on the identified plant (beyond Table 3.2).

Table 3.2, and the delay-aware rule built on it (docs/delay_aware_tuning.md), fix two settings
that matter on a delayed plant with a deadband: ``b0 = K`` and a compensator set exactly at the
identified deadband. On the thesis's delayed vehicle (Section 4.5.2) the best tunings of the
same controller family use a larger ``b0`` (lower loop gain for the same observer, so a higher
``omega_CL`` is bearable) and a deadband compensator a few percent above the deadband (it also
covers the residual deadband ``|u_comp| <= g`` that the practical inverse (3.5) leaves), and
they reach a markedly lower NRMSE at the same HFR (docs/delay_aware_tuning.md, section 7).

Once the standstill experiments have identified the plant, the validation task itself can be
simulated: :func:`search_tuning` runs the thesis's sine sweep in the batch simulation
(:func:`~steertune_ros.core.simulate.batch_closed_loop`) on the identified plant, over a grid
around the rule's tuning (``b0`` scale, ``omega_CL``, ``k_ESO``, ESO input delay none or the
identified delay, deadband compensation scale). The best candidates on the identified plant are
then run on a set of perturbed plants (:func:`perturbed_plants`: K, the delay/lag split, their
sum, the deadband and the hysteresis moved by the identification uncertainty, other noise
realisations). A tuning qualifies only if it meets HFR <= 0.01 and < 2 % saturation, with a
margin, on every one of them; among those the one with the lowest mean NRMSE over them wins.
Where none of the best candidates qualifies (a plant at the edge of saturating on the sweep,
whose fastest tunings all saturate on the low-gain corner), the next best ones in nominal order
are checked, until one qualifies or none is left. The rule's own tuning is always a candidate,
so the search never returns a tuning that does worse than the rule on those plants; if nothing
qualifies the rule's tuning is kept and the result says why.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import multiprocessing
from dataclasses import dataclass, field, replace
from typing import Callable, NamedTuple, Optional

import numpy as np

from .checks import noise_seed
from .deadband import PRACTICAL_G, direction_gain_limits, effective_window
from .plant import PlantConfig
from .plant_id import THETA_MAX
from .reference import sine_sweep
from .simulate import Tunings, batch_closed_loop
from .tuning_rule import AdrcTuning, thesis_rule

__all__ = [
    'COMPENSATOR_MAX',
    'compensated',
    'SearchError',
    'SearchConfig',
    'Uncertainty',
    'SearchResult',
    'perturbed_plants',
    'Candidate',
    'candidate_grid',
    'search_tuning',
    'search_tuning_in_subprocess',
]


COMPENSATOR_MAX = 0.99
"""Largest compensator half-width [V_max] (the controller's parameter range)."""


def compensated(d, scale):
    """Compensator half-width(s) for identified half-width(s) `d` at deadband `scale`.

    What the search simulates is what the controller is given (`TuningReport`): ``d * scale``,
    capped at `COMPENSATOR_MAX`. Scalars or arrays.
    """
    return np.minimum(np.asarray(d, dtype=float) * scale, COMPENSATOR_MAX)


class SearchError(ValueError):
    """Invalid search input."""


@dataclass(frozen=True)
class SearchConfig:
    """Grid, constraints and robustness settings of :func:`search_tuning`.

    Attributes
    ----------
    b0_factors : tuple of float
        ``b0`` as multiples of the rule's ``b0`` (K for order 1, K/tau for order 2).
    omega_factors : tuple of float
        ``omega_CL`` as multiples of the Table 3.2 bandwidth of the identified ``(K, tau)``.
    k_eso : tuple of float
        Observer bandwidth ratios, down to 2, below the thesis's [3, 5]: a slower observer
        passes less sensor noise into the command, so a higher omega_CL is bearable. On the
        4.5.2 plant it pays with the ESO fed the delayed command (which then models the delay
        rather than estimating it as disturbance), not without: the plain family's best with
        k_ESO 2-2.5 is 14-19 % worse than with k_ESO 8 (seeds 1 and 8;
        docs/delay_aware_tuning.md, section 6).
    deadband_scales : tuple of float
        Compensator half-widths as multiples of the identified ones (start and stop alike).
    hfr_max, saturation_max : float
        The validation constraints (thesis: HFR <= 0.01; this project: < 2 % of the samples at
        the command limit).
    nominal_margin : float
        On the nominal plant a candidate must meet ``nominal_margin`` times both constraints to
        be checked on the perturbed plants (it leaves room for what the perturbations add).
    robust_margin : float
        On every perturbed plant the selected tuning must meet ``robust_margin`` times both
        constraints (room for what the perturbations do not cover: the HFR rises steeply
        near the edge of a limit cycle).
    refine : bool
        After the grid, also check the tunings half a grid step around the winner (in b0,
        omega_CL and the deadband scale) on the perturbed plants.
    n_robust : int
        Best nominal candidates checked on the perturbed plants (the rule's tuning is added);
        where none of them qualifies, the next `n_robust` in nominal order, and so on.
    seed : int
        Noise seed of the nominal plant; the perturbed plants use ``seed + 1, seed + 2, ...``.
    sweep_duration : float
        Length of the design sweep [s] (the thesis's 0.02 -> 0.3 Hz sweep).
    """

    b0_factors: tuple = (1.0, 1.4, 2.0, 2.8, 4.0)
    omega_factors: tuple = tuple(float(w) for w in np.geomspace(0.5, 4.5, 10))
    k_eso: tuple = (2.0, 2.5, 3.0, 4.0, 5.0)
    deadband_scales: tuple = (1.0, 1.05, 1.1, 1.15, 1.2)
    hfr_max: float = 0.01
    saturation_max: float = 0.02
    nominal_margin: float = 0.7
    robust_margin: float = 0.9
    refine: bool = True
    n_robust: int = 24
    seed: int = 1
    sweep_duration: float = 200.0

    def __post_init__(self) -> None:
        for name in ('b0_factors', 'omega_factors', 'k_eso', 'deadband_scales'):
            values = getattr(self, name)
            if (not isinstance(values, tuple) or not values
                    or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0
                               for v in values)):
                raise SearchError(f'{name} must be a non-empty tuple of positive numbers, '
                                  f'got {values!r}')
        for name in ('hfr_max', 'saturation_max', 'nominal_margin', 'robust_margin'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 < v <= 1.0):
                raise SearchError(f'{name} must lie in (0, 1], got {v!r}')
        if not isinstance(self.refine, bool):
            raise SearchError(f'refine must be a bool, got {self.refine!r}')
        if isinstance(self.n_robust, bool) or not isinstance(self.n_robust, int) \
                or self.n_robust < 1:
            raise SearchError(f'n_robust must be a positive int, got {self.n_robust!r}')
        noise_seed(self.seed, SearchError)
        if not (isinstance(self.sweep_duration, (int, float)) and self.sweep_duration >= 20.0):
            raise SearchError(f'sweep_duration must be >= 20 s, got {self.sweep_duration!r}')


@dataclass(frozen=True)
class Uncertainty:
    """How far each identified value may be off: the perturbation of the robustness check.

    The step fit pins the sum ``theta + tau`` (the offset of the ramp asymptote of
    ``K e^{-theta s}/(s (tau s + 1))``) much better than the split between delay and lag: on
    the 4.5.2 plant, with one step per direction, the split moves by up to 20 ms from seed to
    seed while the sum stays within 5 ms. The corners therefore move theta and tau against
    each other by `theta` (as far as the plant allows: `perturbed_plants`) and their sum by
    `lag_sum`, instead of moving both the same way. Where the steps cannot split the sum at
    all (a short lag behind a long delay under noise), `theta` spans the whole split.

    Attributes
    ----------
    K_rel : float
        Relative error of K (also covers a gain that differs by direction).
    theta : float
        Error of the delay/lag split [s]: theta moves by it, tau by its negative.
    lag_sum : float
        Error of theta + tau [s].
    deadband_rel : float
        Relative error of the deadband half-widths.
    hysteresis_rel : float
        How much wider than identified the start/stop hysteresis may be, as a fraction of the
        start half-width (the stop current is read off the ramp back down, a shorter and
        noisier record than the ramp up).
    """

    K_rel: float = 0.05
    theta: float = 0.01
    lag_sum: float = 0.01
    deadband_rel: float = 0.01
    hysteresis_rel: float = 0.02

    def __post_init__(self) -> None:
        for name, unit in (('K_rel', ''), ('deadband_rel', ''), ('hysteresis_rel', ''),
                           ('theta', ' s'), ('lag_sum', ' s')):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v < 1.0):
                raise SearchError(f'{name} must lie in [0, 1){unit}, got {v!r}')

    @classmethod
    def from_fit(cls, K: float, K_se: float, theta_se: float,
                 floor: "Uncertainty" = None, lag_sum_se: float = float('nan')) -> "Uncertainty":
        """Three standard errors of the fit, but never less than `floor` (default the class).

        ``theta_se`` is the standard error of the delay, which is that of the split (the fit
        trades theta against tau one for one); ``lag_sum_se`` that of ``theta + tau`` (NaN:
        the floor's `lag_sum`).
        """
        floor = floor or cls()

        def three(se, scale=1.0):
            return 3.0 * se / scale if math.isfinite(se) and se > 0 else 0.0

        return replace(floor, K_rel=min(0.5, max(floor.K_rel, three(K_se, K))),
                       lag_sum=min(THETA_MAX, max(floor.lag_sum, three(lag_sum_se))),
                       theta=min(THETA_MAX, max(floor.theta, three(theta_se))))


@dataclass(frozen=True)
class SearchResult:
    """Outcome of :func:`search_tuning`.

    Attributes
    ----------
    tuning : AdrcTuning
        The selected tuning (the rule's when nothing beat it).
    deadband_scale : float
        Multiply the identified deadband half-widths by this for the compensator.
    nrmse : float
        Mean NRMSE of the selected tuning over the nominal and perturbed plants (the objective).
    nrmse_worst, hfr, saturation : float
        Its worst NRMSE, HFR and saturation fraction over those plants.
    nrmse_nominal : float
        Its NRMSE on the nominal plant.
    rule_nrmse : float
        Mean NRMSE of the rule's tuning over the same plants (NaN if it failed a constraint).
    n_candidates, n_checked : int
        Tunings simulated on the nominal plant, and checked on the perturbed plants.
    from_rule : bool
        True if the rule's tuning was kept.
    reason : str
        Why the rule's tuning was kept, or ``""``.
    rule : AdrcTuning or None
        The rule's tuning the search started from.
    uncertainty : Uncertainty
        The perturbation the tuning was checked against.
    landscape : dict
        The nominal plant's NRMSE over the grid: ``omega_cl`` and ``k_eso`` (the axes) and
        ``nrmse[i][j]``, the best over the other settings at ``k_eso[i]``, ``omega_cl[j]``
        (None where every such candidate saturated); empty without a grid.
    checked : list
        ``[omega_cl, k_eso, nrmse_nominal, nrmse_mean, nrmse_worst, qualified]`` of every
        tuning checked on the perturbed plants, the rule's first.
    """

    tuning: AdrcTuning
    deadband_scale: float
    nrmse: float
    nrmse_worst: float
    hfr: float
    saturation: float
    nrmse_nominal: float
    rule_nrmse: float
    n_candidates: int
    n_checked: int
    from_rule: bool
    reason: str = ''
    rule: Optional[AdrcTuning] = None
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    landscape: dict = field(default_factory=dict)
    checked: list = field(default_factory=list)

    def as_dict(self) -> dict:
        rule = self.rule
        rule_dict = None if rule is None else {
            'order': rule.order, 'b0': rule.b0, 'omega_cl': rule.omega_cl, 'k_eso': rule.k_eso,
            'half_gain': rule.half_gain, 'input_delay': rule.input_delay}
        return {'deadband_scale': self.deadband_scale, 'nrmse': self.nrmse,
                'nrmse_worst': self.nrmse_worst, 'hfr': self.hfr,
                'saturation': self.saturation, 'nrmse_nominal': self.nrmse_nominal,
                'rule_nrmse': self.rule_nrmse, 'n_candidates': self.n_candidates,
                'n_checked': self.n_checked, 'from_rule': self.from_rule, 'reason': self.reason,
                'rule': rule_dict, 'uncertainty': dataclasses.asdict(self.uncertainty),
                'landscape': self.landscape, 'checked': self.checked}


def _scaled_deadband(model: PlantConfig, scale: float) -> dict:
    out = {'d_pos': model.d_pos * scale, 'd_neg': model.d_neg * scale}
    if model.d_stop_pos is not None or model.d_stop_neg is not None:
        out['d_stop_pos'] = model.stop_pos * scale
        out['d_stop_neg'] = model.stop_neg * scale
    return out


def perturbed_plants(model: PlantConfig, unc: Uncertainty, seed: int) -> list:
    """Return the plants a tuning must work on: the model (two noise draws) and five corners.

    * more delay and less lag, the sum too long, K low (least phase margin);
    * less delay and more lag, the sum too short, K high (highest loop gain);
    * smaller deadband with more delay (the compensator over-compensates most: limit cycles);
    * larger deadband with a higher gain (under-compensated: sticking at reversals);
    * stop half-widths ``hysteresis_rel`` of the start ones below the identified ones, with
      more delay: the valve holds on longer than the compensator expects.
    """
    K, tau, th = model.K, model.tau, model.delay
    dd, dK, ds = unc.deadband_rel, unc.K_rel, unc.lag_sum
    # The split moves by `unc.theta` each way, as far as the plant allows: it cannot remove
    # the lag (toward more delay), nor more delay than there is (toward more lag).
    dth = min(unc.theta, 0.8 * tau) if th > 0 else 0.0
    dth_lag = min(unc.theta, th)
    limit = 0.999 * model.v_max

    def plant(k, **kw):
        if 'deadband' in kw:
            db = _scaled_deadband(model, kw.pop('deadband'))
            kw.update({key: min(v, limit) for key, v in db.items()})
        if 'K' in kw and model.K_neg is not None:   # the gain error moves both directions
            kw['K_neg'] = model.K_neg * kw['K'] / K
        return replace(model, seed=seed + k, **kw)

    # theta = 0 was identified as no significant delay: the corners still add the sum error
    return [
        replace(model, seed=seed),
        plant(1),
        plant(2, K=K * (1 - dK), tau=tau - dth, delay=th + dth + ds),
        plant(3, K=K * (1 + dK), tau=tau + dth_lag, delay=max(0.0, th - dth_lag - ds)),
        plant(4, deadband=1 - dd, tau=tau - dth, delay=th + dth),
        plant(5, deadband=1 + dd, K=K * (1 + dK)),
        plant(6, tau=tau - dth, delay=th + dth,
              d_stop_pos=max(0.0, model.stop_pos - unc.hysteresis_rel * model.d_pos),
              d_stop_neg=max(0.0, model.stop_neg - unc.hysteresis_rel * model.d_neg)),
    ]


class Candidate(NamedTuple):
    """One tuning the search simulates: the ADRC settings and the deadband compensation scale
    (the identified half-widths times `deadband_scale`)."""

    order: int
    b0: float
    omega_cl: float
    k_eso: float
    input_delay: int
    deadband_scale: float


def candidate_grid(rule: AdrcTuning, K: float, tau: float, delay_samples,
                   config: SearchConfig) -> list:
    """Return the `Candidate` rows of the search grid.

    The first row is the rule's tuning at deadband scale 1. `delay_samples` is the identified
    delay in samples; a delay off the sample lattice offers both neighbouring sample counts
    (17.5 samples: 17 and 18), none of which is the delay, so the search, not rounding,
    decides which the ESO is fed.
    """
    omega_t = thesis_rule(K, tau).omega_cl
    q = float(delay_samples)
    delays = sorted({0, math.floor(q + 1e-9), math.ceil(q - 1e-9)})
    rows = [Candidate(rule.order, rule.b0, rule.omega_cl, rule.k_eso, rule.input_delay, 1.0)]
    for b, w, k, n, s in itertools.product(config.b0_factors, config.omega_factors,
                                           config.k_eso, delays, config.deadband_scales):
        rows.append(Candidate(rule.order, rule.b0 * b, omega_t * w, k, n, s))
    return rows


BLOCK = 256
"""Candidate columns simulated per call that keeps their command histories for the HFR (8
bytes per sample and column: 41 MB for the 200 s sweep). The search reports its progress after
each call."""

SCORE_BLOCK = 1024
"""Candidate columns per call without command histories (NRMSE and saturation only, memory
O(columns)): fewer and longer calls of the compiled loop, each of which first has to wake its
threads."""


class _Progress:
    """Columns simulated so far against an estimate of the whole search, for a callback."""

    def __init__(self, callback: Optional[Callable[[int, int], None]], total: int) -> None:
        self.callback = callback
        self.done = 0
        self.total = total

    def add(self, columns: int) -> None:
        self.done += columns
        self.total = max(self.total, self.done)
        if self.callback is not None:
            self.callback(self.done, self.total)


def _simulate(plants, rows, model: PlantConfig, g: float, reference: np.ndarray,
              half_gain: bool, gain_scales=(1.0, 1.0), *, hfr: bool = True,
              stop_saturated: Optional[float] = None,
              progress: Optional[_Progress] = None) -> dict:
    """Run candidate ``rows`` on ``plants`` (one plant for all rows, or one per row).

    In blocks of `BLOCK` columns (`SCORE_BLOCK` without the HFR), each counted on `progress`;
    ``hfr=False`` skips the HFR (and with it the storage of every command history),
    `stop_saturated` stops a column at that fraction of saturated samples
    (`batch_closed_loop`).
    """
    block = BLOCK if hfr else SCORE_BLOCK
    if len(rows) > block:
        parts = [_simulate(plants if isinstance(plants, PlantConfig) else plants[a:a + block],
                           rows[a:a + block], model, g, reference, half_gain, gain_scales,
                           hfr=hfr, stop_saturated=stop_saturated, progress=progress)
                 for a in range(0, len(rows), block)]
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    a = dict(zip(Candidate._fields, np.array(rows, dtype=float).T))
    scale = a['deadband_scale']
    d_hat, d_hat_neg = compensated(model.d_pos, scale), compensated(model.d_neg, scale)
    stops = {}
    if model.d_stop_pos is not None or model.d_stop_neg is not None:
        stops = {'d_stop': np.minimum(compensated(model.stop_pos, scale), d_hat),
                 'd_stop_neg': np.minimum(compensated(model.stop_neg, scale), d_hat_neg)}
    # the window the controller runs with (`controller_config.compensator`)
    u_min, u_max = direction_gain_limits(*gain_scales)
    tun = Tunings(order=a['order'].astype(int), b0=a['b0'], omega_cl=a['omega_cl'],
                  k_eso=a['k_eso'], input_delay=a['input_delay'].astype(int),
                  u_min=u_min, u_max=u_max,
                  half_gain=half_gain, g=effective_window(g, d_hat, d_hat_neg), d_hat=d_hat,
                  d_hat_neg=d_hat_neg, scale_pos=gain_scales[0], scale_neg=gain_scales[1],
                  **stops)
    out = batch_closed_loop(plants, tun, reference, chunk=block, hfr=hfr,
                            stop_saturated=stop_saturated)
    if progress is not None:
        progress.add(len(rows))
    return out


def search_tuning(model: PlantConfig, rule: AdrcTuning, *, delay_samples: int = 0,
                  g: float = PRACTICAL_G, uncertainty: Optional[Uncertainty] = None,
                  config: SearchConfig = SearchConfig(),
                  reference: Optional[np.ndarray] = None,
                  gain_scales: tuple = (1.0, 1.0),
                  progress: Optional[Callable[[int, int], None]] = None) -> SearchResult:
    """Search the ADRC family around `rule` for the most robust tuning on the identified plant.

    Parameters
    ----------
    model : PlantConfig
        The identified plant: K, tau, ``delay`` = theta, deadband (start, and stop where the
        hysteresis is significant), ``noise_sigma`` (sensor noise estimate), normalised valve
        (``v_max = 1``).
    rule : AdrcTuning
        The rule's tuning (Table 3.2 or the delay-aware rule): its order and b0 anchor the
        grid, and it is a candidate itself.
    delay_samples : int
        ESO input delay offered besides 0 (the identified delay in samples; 0: none). When it
        is ``model.delay / model.Ts`` rounded, both sample counts next to that (fractional)
        value are offered (`candidate_grid`).
    g : float
        Window of the practical inverse (3.5).
    uncertainty : Uncertainty, optional
        Perturbation of the robustness check; default :class:`Uncertainty()`.
    config : SearchConfig
        Grid and constraints.
    reference : ndarray, optional
        Design reference sampled at ``model.Ts``; default the thesis sweep of
        ``config.sweep_duration``.
    gain_scales : tuple of float
        The controller's command scaling by direction (`deadband.direction_gain`), for a model
        whose gain differs by direction (``model.K_neg``).
    progress : callable, optional
        Called as ``progress(done, total)`` after each block of simulated closed loops: the
        loops run so far and an estimate of all the search will run (it grows when the HFR
        check needs more candidates than planned; ``done == total`` at the end).

    Raises
    ------
    SearchError
        On bad input.
    """
    if not isinstance(model, PlantConfig):
        raise SearchError(f'model must be a PlantConfig, got {type(model).__name__}')
    if model.v_max != 1.0:
        raise SearchError(f'model must have a normalised valve (v_max = 1), got {model.v_max}')
    if not isinstance(rule, AdrcTuning):
        raise SearchError(f'rule must be an AdrcTuning, got {type(rule).__name__}')
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, (int, np.integer)) \
            or delay_samples < 0:
        raise SearchError(f'delay_samples must be a non-negative int, got {delay_samples!r}')
    if not isinstance(config, SearchConfig):
        raise SearchError(f'config must be a SearchConfig, got {type(config).__name__}')
    unc = uncertainty if uncertainty is not None else Uncertainty()
    if not isinstance(unc, Uncertainty):
        raise SearchError(f'uncertainty must be an Uncertainty, got {type(unc).__name__}')
    if reference is None:
        _, reference = sine_sweep(model.Ts, duration=config.sweep_duration)
    frac = model.delay / model.Ts if delay_samples else 0.0
    rows = candidate_grid(rule, model.K, model.tau,
                          frac if abs(frac - delay_samples) < 1.0 else delay_samples, config)
    hfr_max, sat_max = config.hfr_max, config.saturation_max
    plants = perturbed_plants(model, unc, config.seed + 1)
    n_local = 26 if config.refine else 0       # `_neighbours`: 3 x 3 x 3 - 1
    count = _Progress(progress, len(rows) + 2 * config.n_robust
                      + len(plants) * (1 + config.n_robust + n_local))
    # 1. every candidate on the nominal plant: NRMSE and saturation first (a candidate stops
    # where its saturation disqualifies it), then the HFR (its spectrum needs the whole
    # command history) of the best ones, in NRMSE order, until n_robust qualify; the same
    # candidates as the HFR of all of them would select
    nominal = replace(model, seed=config.seed)
    margin = config.nominal_margin
    nom = _simulate(nominal, rows, model, g, reference, rule.half_gain, gain_scales,
                    hfr=False, stop_saturated=margin * sat_max, progress=count)
    ok = nom['saturation'] < margin * sat_max
    landscape = _landscape(rows, nom['nrmse'], ok)
    ok[0] = False                       # the rule is checked regardless, below
    order = iter(int(j) for j in np.flatnonzero(ok)[np.argsort(nom['nrmse'][ok], kind='stable')])
    passed: list = []                   # passed the nominal HFR, not yet checked robustly
    blocks = itertools.count()

    def next_qualified(count_needed: int) -> list:
        # the next candidates in nominal NRMSE order that meet the HFR on the nominal plant,
        # their spectra simulated 2 n_robust at a time
        while len(passed) < count_needed:
            block = list(itertools.islice(order, 2 * config.n_robust))
            if not block:
                break
            if next(blocks):            # the estimate holds one block
                count.total += len(block)
            spectra = _simulate(nominal, [rows[j] for j in block], model, g, reference,
                                rule.half_gain, gain_scales, progress=count)
            passed.extend(j for j, h in zip(block, spectra['hfr']) if h <= margin * hfr_max)
        taken = passed[:count_needed]
        del passed[:count_needed]
        return taken

    # 2. the rule and the best nominal candidates on every perturbed plant, in one batch; where
    # none of them qualifies there, the next best nominal ones, until one does or none is left
    rm = config.robust_margin

    cands: list = []                    # the tunings checked there, in order
    per: dict = {}                      # their NRMSE, HFR and saturation, one row per tuning
    ok = np.zeros(0, dtype=bool)        # whether each met the constraints on every plant

    def check(new: list) -> None:
        # run the tunings `new` on every perturbed plant and append them to cands, per, ok
        nonlocal per, ok
        res = _simulate([p for _ in new for p in plants], [c for c in new for _ in plants],
                        model, g, reference, rule.half_gain, gain_scales, progress=count)
        rows_new = {key: res[key].reshape(len(new), len(plants)) for key in res}
        cands.extend(new)
        per = {key: np.vstack([per[key], value]) if per else value
               for key, value in rows_new.items()}
        ok = np.concatenate([ok, (rows_new['hfr'].max(axis=1) <= rm * hfr_max)
                             & (rows_new['saturation'].max(axis=1) < rm * sat_max)])

    checked = [0] + next_qualified(config.n_robust)
    check([rows[j] for j in checked])
    rule_nrmse = float(per['nrmse'][0].mean()) if ok[0] else float('nan')
    while not ok[1:].any():
        more = next_qualified(config.n_robust)
        if not more:
            break
        count.total += len(plants) * len(more)
        checked += more
        check([rows[j] for j in more])
    # 3. refine around the winner: b0, omega_CL and the deadband scale half a grid step either way
    if ok[1:].any() and config.refine:
        i = 1 + int(np.flatnonzero(ok[1:])[np.argmin(per['nrmse'][1:][ok[1:]].mean(axis=1))])
        check(_neighbours(cands[i], config))
    mean = per['nrmse'].mean(axis=1)
    if ok.any():
        # constraints on the worst plant, objective the mean: robust, not the most pessimistic
        i = int(np.flatnonzero(ok)[np.argmin(mean[ok])])
        reason = '' if i else 'no candidate did better than the rule over the perturbed plants'
    else:
        i = 0
        reason = (f'no candidate met HFR <= {rm * hfr_max:g} and saturation < '
                  f'{100 * rm * sat_max:g} % on every perturbed plant')
    best = cands[i]
    if i == 0:
        tuning, scale = rule, 1.0
    else:
        tuning = AdrcTuning(order=int(best.order), b0=float(best.b0),
                            omega_cl=float(best.omega_cl), k_eso=float(best.k_eso),
                            half_gain=rule.half_gain, rule=f'search around {rule.rule}',
                            input_delay=int(best.input_delay))
        scale = best.deadband_scale
    count.total = count.done
    count.add(0)
    worst = {key: float(per[key][i].max()) for key in ('nrmse', 'hfr', 'saturation')}
    return SearchResult(tuning=tuning, deadband_scale=float(scale), nrmse=float(mean[i]),
                        nrmse_worst=worst['nrmse'], hfr=worst['hfr'],
                        saturation=worst['saturation'],
                        nrmse_nominal=float(per['nrmse'][i][0]), rule_nrmse=rule_nrmse,
                        n_candidates=len(rows) + len(cands) - len(checked),
                        n_checked=len(cands), from_rule=(i == 0), reason=reason, rule=rule,
                        uncertainty=unc, landscape=landscape,
                        checked=[[float(c.omega_cl), float(c.k_eso), float(per['nrmse'][j][0]),
                                  float(mean[j]), float(per['nrmse'][j].max()), bool(ok[j])]
                                 for j, c in enumerate(cands)])


def _landscape(rows, nrmse: np.ndarray, usable: np.ndarray) -> dict:
    """The nominal NRMSE of the grid rows (all but the rule's, row 0) over (k_ESO, omega_CL),
    the best over b0, delay and deadband scale; None where every candidate at that point was
    unusable."""
    grid = rows[1:]
    if not grid:
        return {}
    omegas = sorted({float(r.omega_cl) for r in grid})
    ks = sorted({float(r.k_eso) for r in grid})
    col = {w: j for j, w in enumerate(omegas)}
    line = {k: i for i, k in enumerate(ks)}
    best = np.full((len(ks), len(omegas)), np.inf)
    for row, e, ok in zip(grid, nrmse[1:], usable[1:]):
        if ok:
            i, j = line[float(row.k_eso)], col[float(row.omega_cl)]
            best[i, j] = min(best[i, j], float(e))
    return {'omega_cl': omegas, 'k_eso': ks,
            'nrmse': [[v if math.isfinite(v) else None for v in map(float, r)] for r in best]}


def _half_step(values) -> float:
    """Half the geometric grid step of `values` (a ratio > 1), 1.1 for a one-point grid."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size < 2:
        return 1.1
    return float(np.sqrt(np.exp(np.mean(np.diff(np.log(v))))))


def _neighbours(row: Candidate, config: "SearchConfig") -> list:
    """Candidates half a grid step around `row` in b0, omega_CL and the deadband scale."""
    b0, omega, scale = row.b0, row.omega_cl, row.deadband_scale
    fb = _half_step(config.b0_factors)
    fw = _half_step(config.omega_factors)
    ds = config.deadband_scales
    hs = 0.5 * (max(ds) - min(ds)) / (len(ds) - 1) if len(ds) > 1 else 0.025
    out = []
    for bb, ww, ss in itertools.product((b0 / fb, b0, b0 * fb), (omega / fw, omega, omega * fw),
                                        (scale - hs, scale, scale + hs)):
        if (bb, ww, ss) != (b0, omega, scale) and ss >= 1.0:
            out.append(row._replace(b0=bb, omega_cl=ww, deadband_scale=ss))
    return out


def _search_child(conn, model, rule, kwargs) -> None:
    """Body of the search process: send ("progress", done, total) as it goes, then ("ok",
    result) or ("error", text)."""
    try:
        def progress(done, total):
            conn.send(('progress', done, total))
        conn.send(('ok', search_tuning(model, rule, progress=progress, **kwargs)))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the caller
        conn.send(('error', f'{type(exc).__name__}: {exc}'))
    finally:
        conn.close()


def search_tuning_in_subprocess(model: PlantConfig, rule: AdrcTuning, *,
                                cancelled: Optional[Callable[[], bool]] = None,
                                progress: Optional[Callable[[int, int], None]] = None,
                                poll: float = 0.1, **kwargs) -> SearchResult:
    """Run :func:`search_tuning` in a fresh process and return its result.

    The search is seconds of the compiled loop on every core and of numpy and Python between
    its calls; in the calling process a 100 Hz loop in another thread (the CAN bridge, an
    experiment returning the vehicle to centre) would be late by up to tens of milliseconds
    (``bench/bench_search_isolation.py``). In its own process it shares the cores, not the
    GIL. The result is the same object :func:`search_tuning` returns (same inputs, same code,
    same numbers).

    Parameters
    ----------
    model, rule, **kwargs
        As for :func:`search_tuning`.
    cancelled : callable, optional
        Polled every `poll` seconds; when it returns True the search process is terminated and
        `SearchError` raised (a node shutting down).
    progress : callable, optional
        Called in this process as the search reports progress (see :func:`search_tuning`).
    poll : float
        Polling period [s].

    Raises
    ------
    SearchError
        If the search fails (its message), is cancelled, or its process dies.
    """
    ctx = multiprocessing.get_context('spawn')
    receiver, sender = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_search_child, args=(sender, model, rule, kwargs),
                       name='steertune-tuning-search', daemon=True)
    proc.start()
    sender.close()
    try:
        while True:
            if receiver.poll(poll):
                try:
                    status, *value = receiver.recv()
                except EOFError:
                    raise SearchError('the tuning search process ended without a result') \
                        from None
                if status != 'progress':
                    value = value[0]
                    break
                if progress is not None:
                    progress(*value)
                continue
            if not proc.is_alive() and not receiver.poll(0):   # nothing left to read
                raise SearchError(f'the tuning search process died (exit code {proc.exitcode})')
            if cancelled is not None and cancelled():
                raise SearchError('tuning search cancelled')
    finally:
        if proc.is_alive():
            proc.join(timeout=1.0)
        if proc.is_alive():
            proc.terminate()
            proc.join(timeout=5.0)
        receiver.close()
    if status == 'error':
        raise SearchError(f'tuning search failed: {value}')
    return value
