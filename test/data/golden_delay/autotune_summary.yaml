ok: true
validated: false
reason: ''
params_file: test/data/golden_delay/controller.yaml
tuning:
  status: applied
  stage: tuning
  reason: ''
  rule: delay_aware
  deadband:
    d_pos: 0.5398499999999999
    d_neg: 0.5398499999999999
    delay_shift_samples: 29
    d_stop_pos: 0.5023370986156025
    d_stop_neg: 0.49918758776230326
    fits:
      start_pos:
        d_hat: 0.5398499999999999
        rmse: 0.00201648508700125
        n_samples: 1929
      stop_pos:
        d_hat: 0.4950000000000001
        rmse: 0.0019588251005552243
        n_samples: 694
      start_neg:
        d_hat: 0.5398499999999999
        rmse: 0.0019990509445899167
        n_samples: 1932
      stop_neg:
        d_hat: 0.5077499999999999
        rmse: 0.0018471727619311397
        n_samples: 710
    flow_lines:
      neg:
        d_hat: 0.49850975179265516
        d_se: 0.0009284920271975474
        K: 0.14455866101459128
        K_se: 0.00023256495847983344
        n_levels: 2
      pos:
        d_hat: 0.5028299703357084
        d_se: 0.0008553004720442924
        K: 0.14568081667759428
        K_se: 0.00022992416064664323
        n_levels: 2
  plant:
    K: 0.14512614610954291
    tau: 0.12342075491536296
    theta: 0.16603293073515563
    K_se: 0.00016350659955344945
    tau_se: 0.004846784152276794
    theta_se: 0.0045286316773288544
    fits:
      pos:
        K: 0.16386419262909685
        tau: 0.13492498070877737
        theta: 0.14675316568973878
        K_se: 0.00018919034103745806
        tau_se: 0.018426064067618184
        theta_se: 0.018509521603425495
        rmse: 0.0018680616917258104
        r2: 0.9995759708043263
        n_samples: 485
        nfev: 4
        model: lag_delay
      neg:
        K: 0.16437940007716945
        tau: 0.14594134012979298
        theta: 0.14363292715403653
        K_se: 0.000208297484437806
        tau_se: 0.019517983698954047
        theta_se: 0.01958399376679411
        rmse: 0.002035842938016749
        r2: 0.9995009974117045
        n_samples: 486
        nfev: 4
        model: lag_delay
      pos_2:
        K: 0.1486167712442125
        tau: 0.12970227207361326
        theta: 0.16126422930062131
        K_se: 0.0003213546660764118
        tau_se: 0.011939786023842795
        theta_se: 0.010964766083073462
        rmse: 0.0018527728723282562
        r2: 0.9994913836767885
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_2:
        K: 0.14804080201868774
        tau: 0.12063116733172173
        theta: 0.165331600813168
        K_se: 0.00038451902239114877
        tau_se: 0.014869752411561325
        theta_se: 0.013770297377980408
        rmse: 0.00227041346741993
        r2: 0.9992328979078016
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_3:
        K: 0.14854561123214857
        tau: 0.1270488073278844
        theta: 0.1677692156286205
        K_se: 0.00032919306178129826
        tau_se: 0.012320160479209334
        theta_se: 0.011337559578010324
        rmse: 0.0019031051744736118
        r2: 0.9994626177638071
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_3:
        K: 0.14789686160588608
        tau: 0.09329082469257036
        theta: 0.1939803611707836
        K_se: 0.0003024200364552361
        tau_se: 0.013158243365590523
        theta_se: 0.012456942673882157
        rmse: 0.00189142131918809
        r2: 0.9994703345554307
        n_samples: 250
        nfev: 5
        model: lag_delay
      pos_4:
        K: 0.14898056102668633
        tau: 0.1355078955852164
        theta: 0.15846606006029818
        K_se: 0.0003317503081012296
        tau_se: 0.01203383885367427
        theta_se: 0.010991197902745428
        rmse: 0.0018837416925773579
        r2: 0.9994752515287457
        n_samples: 250
        nfev: 5
        model: lag_delay
      neg_4:
        K: 0.14770018883166178
        tau: 0.11408681429272881
        theta: 0.1698234512357441
        K_se: 0.00031928710679958927
        tau_se: 0.012708291502748265
        theta_se: 0.011833649164592959
        rmse: 0.0019152904519258655
        r2: 0.999453923980798
        n_samples: 250
        nfev: 3
        model: lag_delay
  controller:
    order: 1
    b0: 0.29025229221908583
    omega_cl: 7.050429332435452
    k_eso: 2.5
    half_gain: true
    input_delay: 16
    deadband_pos: 0.593835
    deadband_neg: 0.593835
    deadband_stop_pos: 0.5525708084771628
    deadband_stop_neg: 0.5491063465385336
    g: 0.1
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.16753820510262404
    nrmse_worst: 0.18481821779066468
    hfr: 0.008567194918807988
    saturation: 0.0
    nrmse_nominal: 0.16743802949996
    rule_nrmse: 0.3036071665112038
    n_candidates: 3777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14512614610954291
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 17
    uncertainty:
      K_rel: 0.05
      theta: 0.013585895031986563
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
