ok: true
validated: false
reason: ''
params_file: test/data/golden_asymmetric/controller.yaml
tuning:
  status: applied
  stage: tuning
  reason: ''
  rule: delay_aware
  deadband:
    d_pos: 0.44865
    d_neg: 0.35009999999999997
    delay_shift_samples: 10
    d_stop_pos: 0.44865
    d_stop_neg: 0.35009999999999997
    fits:
      start_pos:
        d_hat: 0.44865
        rmse: 0.0019878599654628076
        n_samples: 1475
      stop_pos:
        d_hat: 0.45375
        rmse: 0.0019301750051923738
        n_samples: 476
      start_neg:
        d_hat: 0.35009999999999997
        rmse: 0.0020034501801995904
        n_samples: 846
      stop_neg:
        d_hat: 0.35685000000000006
        rmse: 0.0019829084440182586
        n_samples: 503
  plant:
    K: 0.20001404352459118
    tau: 0.09937986763130807
    theta: 1.0e-10
    K_se: 0.00032017723000029257
    tau_se: 0.007675860777501939
    theta_se: 0.007042994982366486
    fits:
      pos:
        K: 0.2001524642024552
        tau: 0.10044543884580225
        theta: 1.0e-10
        K_se: 0.0004478327502872527
        tau_se: 0.010667022320749736
        theta_se: 0.009775290089162945
        rmse: 0.0020160987825996943
        r2: 0.9994850746764543
        n_samples: 195
        nfev: 1
        model: lag_delay
      neg:
        K: 0.1998693079151975
        tau: 0.09823559584173014
        theta: 1.0e-10
        K_se: 0.0004579341815831566
        tau_se: 0.011053926167810051
        theta_se: 0.010156226466143963
        rmse: 0.0020777801659509726
        r2: 0.9994517658267126
        n_samples: 195
        nfev: 1
        model: lag_delay
  controller:
    order: 1
    b0: 0.951432494639631
    omega_cl: 7.965793368643143
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.5271637499999999
    deadband_neg: 0.4113674999999999
    deadband_stop_pos: 0.5271637499999999
    deadband_stop_neg: 0.4113674999999999
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.007 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.13710515441193824
    nrmse_worst: 0.1496045911851843
    hfr: 0.008693708658870414
    saturation: 0.0
    nrmse_nominal: 0.1389401124757948
    rule_nrmse: .nan
    n_candidates: 1027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.20001404352459118
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.021128984947099458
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
