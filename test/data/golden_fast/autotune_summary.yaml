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
    d_pos: 0.38695
    d_neg: 0.3925500000000004
    delay_shift_samples: 7
    d_stop_pos: 0.3868184552664415
    d_stop_neg: 0.386513030722542
    fits:
      start_pos:
        d_hat: 0.38695
        rmse: 0.0020135113282465744
        n_samples: 1876
      start_neg:
        d_hat: 0.3925500000000004
        rmse: 0.0020243918967306454
        n_samples: 1848
      stop_neg:
        d_hat: 0.3862500000000005
        rmse: 0.0019337738382525214
        n_samples: 670
    flow_lines:
      neg:
        d_hat: 0.3865264167423436
        d_se: 0.0007444515396577622
        K: 0.14755965823367673
        K_se: 0.00017769479611479342
        n_levels: 2
      pos:
        d_hat: 0.387095993128181
        d_se: 0.0007051377113164895
        K: 0.14803349439290758
        K_se: 0.0001689748669344409
        n_levels: 2
  plant:
    K: 0.14780848737925836
    tau: 0.07368323766581279
    theta: 0.0
    K_se: 0.00012244995717410834
    tau_se: 0.0013434825061401459
    theta_se: .nan
    fits:
      pos:
        K: 0.14803494605066403
        tau: 0.07650220542493275
        theta: 0.0
        K_se: 0.00016192754571661943
        tau_se: 0.005774788100056727
        theta_se: .nan
        rmse: 0.0019483844298928304
        r2: 0.9994792365171509
        n_samples: 500
        nfev: 4
        model: lag
      neg:
        K: 0.1501117865317969
        tau: 0.07348390657908976
        theta: 0.0
        K_se: 0.00016393952610378948
        tau_se: 0.005769231694663359
        theta_se: .nan
        rmse: 0.00197808643940389
        r2: 0.9994780381031247
        n_samples: 500
        nfev: 4
        model: lag
      pos_2:
        K: 0.1479466866865181
        tau: 0.07819651903984307
        theta: 0.0
        K_se: 0.0002606413714114703
        tau_se: 0.0036963778124634154
        theta_se: .nan
        rmse: 0.002052196532700249
        r2: 0.9994167402095415
        n_samples: 250
        nfev: 4
        model: lag
      neg_2:
        K: 0.14786698866307357
        tau: 0.07010284637898137
        theta: 0.0
        K_se: 0.00027958713362231957
        tau_se: 0.003977527627965051
        theta_se: .nan
        rmse: 0.0022361576222203975
        r2: 0.9993088866275038
        n_samples: 250
        nfev: 4
        model: lag
      pos_3:
        K: 0.1478579785187543
        tau: 0.06937381984048224
        theta: 0.0
        K_se: 0.00021744385280223763
        tau_se: 0.003094357877751171
        theta_se: .nan
        rmse: 0.0017415672421596524
        r2: 0.9995795906283729
        n_samples: 250
        nfev: 4
        model: lag
      neg_3:
        K: 0.147915056020699
        tau: 0.07220428405510891
        theta: 0.0
        K_se: 0.00024016270434135137
        tau_se: 0.003413255560820851
        theta_se: .nan
        rmse: 0.0019130815883030593
        r2: 0.9994934356644446
        n_samples: 250
        nfev: 5
        model: lag
      pos_4:
        K: 0.14833692840893178
        tau: 0.07708066000878512
        theta: 0.0
        K_se: 0.0002462825473661151
        tau_se: 0.003484810561467949
        theta_se: .nan
        rmse: 0.0019433665075496913
        r2: 0.9994793235201205
        n_samples: 250
        nfev: 4
        model: lag
      neg_4:
        K: 0.14814440463805145
        tau: 0.07503278469013677
        theta: 0.0
        K_se: 0.00024195202392648856
        tau_se: 0.0034302472197844706
        theta_se: .nan
        rmse: 0.0019168140667032163
        r2: 0.999492717279281
        n_samples: 250
        nfev: 4
        model: lag
  controller:
    order: 1
    b0: 0.2956169747585167
    omega_cl: 7.050429332435452
    k_eso: 2.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.45466624999999994
    deadband_neg: 0.4612462500000004
    deadband_stop_pos: 0.45451168493806865
    deadband_stop_neg: 0.4541528110989868
    g: 0.1
  warnings:
  - 'step in direction +1 and 1 more: delay and lag not separable (delay fit theta
    0.018 s, tau 0.0583 s); used the lag-only fit for every step, tau 0.074 s'
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.094901107648746
    nrmse_worst: 0.10411251066650873
    hfr: 0.00899534411395581
    saturation: 0.0
    nrmse_nominal: 0.09553364755690101
    rule_nrmse: 0.16794876692576907
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14780848737925836
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.01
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
