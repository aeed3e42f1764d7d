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
    d_pos: 0.396
    d_neg: 0.39675
    delay_shift_samples: 79
    d_stop_pos: 0.396
    d_stop_neg: 0.39675
    fits:
      start_pos:
        d_hat: 0.396
        rmse: 0.0019433126888113324
        n_samples: 1062
      stop_pos:
        d_hat: 0.40395
        rmse: 0.002125715760631956
        n_samples: 481
      start_neg:
        d_hat: 0.39675
        rmse: 0.0019907277460992907
        n_samples: 1058
      stop_neg:
        d_hat: 0.4028999999999999
        rmse: 0.0020014165831626486
        n_samples: 484
  plant:
    K: 0.30106661721443956
    tau: 0.7937214263531593
    theta: 1.0000000000000002e-10
    K_se: 0.0031314071576199853
    tau_se: 0.023028100667242198
    theta_se: 0.005928026985195137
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
  controller:
    order: 2
    b0: 0.3189605707526164
    omega_cl: 1.107782763904462
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.4851
    deadband_neg: 0.48601874999999994
    deadband_stop_pos: 0.4851
    deadband_stop_neg: 0.48601874999999994
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.006 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.3851180086693473
    nrmse_worst: 0.40286083572099823
    hfr: 0.008681821635723175
    saturation: 0.0
    nrmse_nominal: 0.386574962594448
    rule_nrmse: .nan
    n_candidates: 1027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.37931018014434026
      omega_cl: 1.96097079880163
      k_eso: 3.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.01778408095558541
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
