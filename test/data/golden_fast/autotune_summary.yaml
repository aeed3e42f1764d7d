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
    K: 0.14776712056044633
    tau: 0.06644203558098555
    theta: 0.0052671120102008966
    K_se: 0.00010193653679510519
    tau_se: 0.0060365744678958
    theta_se: 0.0058674403436418734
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
      pos_2:
        K: 0.14756844591004398
        tau: 0.06611094515338196
        theta: 0.007368314082502069
        K_se: 0.0002405888341966758
        tau_se: 0.014152385240971219
        theta_se: 0.013762109820897803
        rmse: 0.0018505600748431339
        r2: 0.9995244379734513
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_2:
        K: 0.14779025919649585
        tau: 0.050348863389502535
        theta: 0.018137094735617438
        K_se: 0.00024121192836230678
        tau_se: 0.016190247053386227
        theta_se: 0.01587324898692277
        rmse: 0.0019159215012315967
        r2: 0.999492118012709
        n_samples: 250
        nfev: 10
        model: lag_delay
      pos_3:
        K: 0.14755314589793336
        tau: 0.05642702539838935
        theta: 0.010629675924679472
        K_se: 0.0002553209909753679
        tau_se: 0.01625707809822544
        theta_se: 0.015888702541914684
        rmse: 0.0020076805949268564
        r2: 0.9994404972167643
        n_samples: 250
        nfev: 5
        model: lag_delay
      neg_3:
        K: 0.14795222481836548
        tau: 0.0728818739252925
        theta: 1.1528829787457823e-23
        K_se: 0.0002405074603317804
        tau_se: 0.013473654789426737
        theta_se: 0.01305024481909913
        rmse: 0.0018276191531791713
        r2: 0.9995376130015704
        n_samples: 250
        nfev: 2
        model: lag_delay
  controller:
    order: 1
    b0: 0.5910684822417853
    omega_cl: 7.050429332435452
    k_eso: 4.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.45401999999999987
    deadband_neg: 0.45543
    deadband_stop_pos: 0.45401999999999987
    deadband_stop_neg: 0.45543
    g: 0.1
  warnings:
  - identified delay 0.005 s (standard error 0.006 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.08979488970128524
    nrmse_worst: 0.09815066946517256
    hfr: 0.008719196520087822
    saturation: 0.0
    nrmse_nominal: 0.09039898445340845
    rule_nrmse: 0.1685000698959109
    n_candidates: 1027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14776712056044633
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.01760232103092562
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
