ok: true
validated: false
reason: ''
params_file: test/data/golden_slow/controller.yaml
tuning:
  status: applied
  stage: tuning
  reason: ''
  rule: delay_aware
  deadband:
    d_pos: 0.39615
    d_neg: 0.39690000000000003
    delay_shift_samples: 78
    d_stop_pos: 0.39615
    d_stop_neg: 0.39690000000000003
    fits:
      start_pos:
        d_hat: 0.39615
        rmse: 0.0019425106429084352
        n_samples: 1063
      stop_pos:
        d_hat: 0.4038
        rmse: 0.0021241018208379378
        n_samples: 482
      start_neg:
        d_hat: 0.39690000000000003
        rmse: 0.0019905867067015618
        n_samples: 1059
      stop_neg:
        d_hat: 0.40274999999999983
        rmse: 0.0019996481042662486
        n_samples: 485
  plant:
    K: 0.2979456525167874
    tau: 0.7770390078227966
    theta: 0.00011758914665460156
    K_se: 0.0017377163672438265
    tau_se: 0.012897767986492564
    theta_se: 0.0034160423405203977
    fits:
      pos:
        K: 0.2994754611360197
        tau: 0.7822979116621598
        theta: 1.0e-10
        K_se: 0.004381718309017585
        tau_se: 0.03227331539632561
        theta_se: 0.008437700329120144
        rmse: 0.0020568538549319217
        r2: 0.9994978434940291
        n_samples: 197
        nfev: 1
        model: lag_delay
      neg:
        K: 0.3027275540468135
        tau: 0.8055699087735064
        theta: 1.0e-10
        K_se: 0.004476768337004244
        tau_se: 0.03286813591607007
        theta_se: 0.008330323377790248
        rmse: 0.0020261741120479668
        r2: 0.9995174471690516
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.29888370378481677
        tau: 0.783527092062412
        theta: 1.0e-10
        K_se: 0.00418659483481019
        tau_se: 0.031048830623994453
        theta_se: 0.008159559335079905
        rmse: 0.0019925911701335177
        r2: 0.9995344070882389
        n_samples: 198
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.296101680255345
        tau: 0.7663498373075587
        theta: 0.0006750210683793757
        K_se: 0.004053502066226866
        tau_se: 0.03027995692144531
        theta_se: 0.008184618521615943
        rmse: 0.002005755750154313
        r2: 0.9995290214364071
        n_samples: 198
        nfev: 3
        model: lag_delay
      pos_3:
        K: 0.2963226447123691
        tau: 0.7676001600737651
        theta: 1.0e-10
        K_se: 0.004446319994295691
        tau_se: 0.03320427518188856
        theta_se: 0.008960511721637022
        rmse: 0.0021961466021824935
        r2: 0.999434042721183
        n_samples: 198
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.2950211158934886
        tau: 0.7605622285155397
        theta: 1.0e-10
        K_se: 0.0040593545509358155
        tau_se: 0.03028074520455252
        theta_se: 0.00821009121378562
        rmse: 0.002004969328191124
        r2: 0.9995216583083077
        n_samples: 197
        nfev: 1
        model: lag_delay
  controller:
    order: 2
    b0: 0.3224309572871936
    omega_cl: 1.1172117688138419
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.48528374999999996
    deadband_neg: 0.4862025
    deadband_stop_pos: 0.48528374999999996
    deadband_stop_neg: 0.4862025
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.003 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.3843420729489614
    nrmse_worst: 0.4015988874362228
    hfr: 0.008700892137632896
    saturation: 0.0
    nrmse_nominal: 0.38578405712107106
    rule_nrmse: .nan
    n_candidates: 1027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.38343718850306907
      omega_cl: 1.9776617998638615
      k_eso: 3.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.010248127021561193
      lag_sum: 0.01
      deadband_rel: 0.01
      hysteresis_rel: 0.02
  tuner_parameters:
    rule: delay_aware
    fit_delay: true
    search: true
    g: 0.1
    Ts: 0.01
validation: {}
