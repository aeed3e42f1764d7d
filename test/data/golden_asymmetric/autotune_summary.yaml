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
    d_pos: 0.45012945557827383
    d_neg: 0.34881245939343763
    delay_shift_samples: 10
    d_stop_pos: 0.45012945557827383
    d_stop_neg: 0.34881245939343763
    fits:
      start_pos:
        d_hat: 0.45415000000000005
        d_se: 0.0035587388620494658
        rmse: 0.0020077410485163823
        n_samples: 1874
      stop_pos:
        d_hat: 0.4482999999999999
        d_se: 0.003597004871318811
        rmse: 0.002001950180744119
        n_samples: 582
      start_neg:
        d_hat: 0.3452499999999999
        d_se: 0.003864866936204239
        rmse: 0.0020129683928752145
        n_samples: 1849
      stop_neg:
        d_hat: 0.35064999999999985
        d_se: 0.0031378127600865877
        rmse: 0.0019426485811019892
        n_samples: 642
    se:
      start_pos: 0.0007734658949011967
      start_neg: 0.0008778712379455413
      stop_pos: 0.0007734658949011967
      stop_neg: 0.0008778712379455413
    flow_lines:
      neg:
        d_hat: 0.3490062567354908
        d_se: 0.0009014330832725496
        K: 0.1994609073094044
        K_se: 0.0002657295936511086
        n_levels: 2
      pos:
        d_hat: 0.4499301174099227
        d_se: 0.0007924081254101436
        K: 0.19999280342999798
        K_se: 0.00029387452731413345
        n_levels: 2
  plant:
    K: 0.19970017148980052
    tau: 0.09896552117906102
    theta: 0.0
    K_se: 0.00019710034088762566
    tau_se: 0.0011699326293275203
    theta_se: .nan
    fits:
      pos:
        K: 0.2031122307719213
        tau: 0.100698312786252
        theta: 0.0
        K_se: 0.0002582885361256047
        tau_se: 0.004618302307924959
        theta_se: .nan
        rmse: 0.0019602530576735794
        r2: 0.9995154052052663
        n_samples: 381
        nfev: 4
        model: lag
      neg:
        K: 0.1984239503027349
        tau: 0.09976302717349018
        theta: 0.0
        K_se: 0.00027137511633081664
        tau_se: 0.00509125214457837
        theta_se: .nan
        rmse: 0.0021240167834972973
        r2: 0.9994250131228442
        n_samples: 388
        nfev: 4
        model: lag
      pos_2:
        K: 0.20087417235692945
        tau: 0.100168485931969
        theta: 0.0
        K_se: 0.00044931290856732516
        tau_se: 0.0034347894968769126
        theta_se: .nan
        rmse: 0.002239096310408002
        r2: 0.9993818970287498
        n_samples: 197
        nfev: 5
        model: lag
      neg_2:
        K: 0.19963280996596264
        tau: 0.09866886030583953
        theta: 0.0
        K_se: 0.0003717005063631552
        tau_se: 0.002879084820045141
        theta_se: .nan
        rmse: 0.0018764554337745059
        r2: 0.9995670698952387
        n_samples: 198
        nfev: 4
        model: lag
      pos_3:
        K: 0.20038301998559277
        tau: 0.10269203961918837
        theta: 0.0
        K_se: 0.00039419297476112264
        tau_se: 0.00303742697512064
        theta_se: .nan
        rmse: 0.001968770440911196
        r2: 0.9995240527142243
        n_samples: 198
        nfev: 4
        model: lag
      neg_3:
        K: 0.1989680705865327
        tau: 0.09476907739366189
        theta: 0.0
        K_se: 0.0003602349859559841
        tau_se: 0.002803567117097043
        theta_se: .nan
        rmse: 0.0018374191211675268
        r2: 0.9995822240855862
        n_samples: 198
        nfev: 4
        model: lag
      pos_4:
        K: 0.2003483769082482
        tau: 0.09682521310236326
        theta: 0.0
        K_se: 0.00041463066762206964
        tau_se: 0.003161449436773277
        theta_se: .nan
        rmse: 0.002066195385473722
        r2: 0.9994652425104663
        n_samples: 196
        nfev: 4
        model: lag
      neg_4:
        K: 0.19928348551535405
        tau: 0.10056013641865617
        theta: 0.0
        K_se: 0.00039724613805252386
        tau_se: 0.0030999283441671584
        theta_se: .nan
        rmse: 0.00201320816804233
        r2: 0.9995022294044592
        n_samples: 199
        nfev: 4
        model: lag
  controller:
    order: 1
    b0: 0.9499394592117373
    omega_cl: 7.965793368643143
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.5289021103044717
    deadband_neg: 0.40985463978728914
    deadband_stop_pos: 0.5289021103044717
    deadband_stop_neg: 0.40985463978728914
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings:
  - 'step in direction -1: delay and lag not separable (delay fit theta 0.019 s, tau
    0.0803 s); used the lag-only fit for every step, tau 0.099 s'
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.13685238295107213
    nrmse_worst: 0.14938743302006785
    hfr: 0.00856618182126217
    saturation: 0.0
    nrmse_nominal: 0.13818534515619596
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.19970017148980052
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
