ok: true
validated: false
reason: ''
params_file: test/data/golden_fast/controller.yaml
tuning:
  status: applied
  stage: tuning
  reason: ''
  rule: delay_aware
  deadband:
    d_pos: 0.38639999999999997
    d_neg: 0.38760000000000006
    delay_shift_samples: 7
    d_stop_pos: 0.38639999999999997
    d_stop_neg: 0.38760000000000006
    fits:
      start_pos:
        d_hat: 0.38639999999999997
        rmse: 0.0019170164012009285
        n_samples: 1160
      stop_pos:
        d_hat: 0.39974999999999994
        rmse: 0.002103067515602555
        n_samples: 528
      start_neg:
        d_hat: 0.38760000000000006
        rmse: 0.0019820759405493856
        n_samples: 1162
      stop_neg:
        d_hat: 0.39824999999999994
        rmse: 0.0019730786932621795
        n_samples: 545
  plant:
    K: 0.14787406678913603
    tau: 0.0734497653667331
    theta: 5.1820778297084856e-11
    K_se: 0.0001852319245127005
    tau_se: 0.01034600517950479
    theta_se: 0.010017342953456259
    fits:
      pos:
        K: 0.1481642780546072
        tau: 0.0758205720220514
        theta: 9.78399568285378e-24
        K_se: 0.00027234257055827686
        tau_se: 0.01492655294222227
        theta_se: 0.014431871473571833
        rmse: 0.0020541258368981415
        r2: 0.9994169372889201
        n_samples: 250
        nfev: 2
        model: lag_delay
      neg:
        K: 0.14762425501650878
        tau: 0.07125759198188418
        theta: 1.0e-10
        K_se: 0.0002526764981606556
        tau_se: 0.014353205642411064
        theta_se: 0.013915556431218275
        rmse: 0.001928009980585746
        r2: 0.9994830373975132
        n_samples: 250
        nfev: 1
        model: lag_delay
  controller:
    order: 1
    b0: 0.7034115694001126
    omega_cl: 6.240251469155714
    k_eso: 5.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.4733399999999999
    deadband_neg: 0.47481
    deadband_stop_pos: 0.4733399999999999
    deadband_stop_neg: 0.47481
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.010 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.09341959047244693
    nrmse_worst: 0.10310715989930341
    hfr: 0.008907173225159824
    saturation: 0.0
    nrmse_nominal: 0.09396225900300152
    rule_nrmse: 0.16914367130271576
    n_candidates: 1027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14787406678913603
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.030052028860368778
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
