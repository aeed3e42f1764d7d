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
    d_pos: 0.45415000000000005
    d_neg: 0.3452499999999999
    delay_shift_samples: 10
    d_stop_pos: 0.45052487060390356
    d_stop_neg: 0.3452499999999999
    fits:
      start_pos:
        d_hat: 0.45415000000000005
        rmse: 0.0020077410485163823
        n_samples: 1874
      stop_pos:
        d_hat: 0.4482999999999999
        rmse: 0.002001950180744119
        n_samples: 582
      start_neg:
        d_hat: 0.3452499999999999
        rmse: 0.0020129683928752145
        n_samples: 1849
      stop_neg:
        d_hat: 0.35064999999999985
        rmse: 0.0019426485811019892
        n_samples: 642
    flow_lines:
      neg:
        d_hat: 0.35037389651502254
        d_se: 0.0009585186816633713
        K: 0.2001138199912597
        K_se: 0.0003007974850492776
        n_levels: 2
      pos:
        d_hat: 0.45065698555823924
        d_se: 0.000804150896405693
        K: 0.20032389467224931
        K_se: 0.00029921765037026394
        n_levels: 2
  plant:
    K: 0.20021941045274402
    tau: 0.0984022678994811
    theta: 0.0012863654141767606
    K_se: 0.00021213517953444904
    tau_se: 0.004059986575671329
    theta_se: 0.0037596299794444535
    fits:
      pos:
        K: 0.20305503006352615
        tau: 0.08705695636240544
        theta: 0.012923474702120947
        K_se: 0.000264047452129861
        tau_se: 0.018671296096046723
        theta_se: 0.01857902855925038
        rmse: 0.0019585689212320043
        r2: 0.9995162375194073
        n_samples: 381
        nfev: 4
        model: lag_delay
      neg:
        K: 0.19843933730579505
        tau: 0.10075767874556105
        theta: 6.682068385779927e-24
        K_se: 0.0002798541900092038
        tau_se: 0.01965908887483244
        theta_se: 0.019549949883635353
        rmse: 0.0021313763435442073
        r2: 0.9994295899956689
        n_samples: 391
        nfev: 2
        model: lag_delay
      pos_2:
        K: 0.20065091715618755
        tau: 0.09831452640315758
        theta: 1.465660647867396e-23
        K_se: 0.00044022211706905745
        tau_se: 0.01083505426402121
        theta_se: 0.009979741437310785
        rmse: 0.0020542494950850105
        r2: 0.9994841998892141
        n_samples: 198
        nfev: 2
        model: lag_delay
      neg_2:
        K: 0.19930582641737626
        tau: 0.09455328071917175
        theta: 1.0e-10
        K_se: 0.00042678827031653087
        tau_se: 0.010797763403727763
        theta_se: 0.009987584881282777
        rmse: 0.00201764980245379
        r2: 0.9994968024647365
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_3:
        K: 0.2004678473208447
        tau: 0.0978142169532546
        theta: 1.430763965775315e-23
        K_se: 0.0004327864659237991
        tau_se: 0.01052318162751759
        theta_se: 0.009681649802435919
        rmse: 0.0019853633311345807
        r2: 0.9995079714095985
        n_samples: 196
        nfev: 2
        model: lag_delay
      neg_3:
        K: 0.20039296832235695
        tau: 0.10250850877737479
        theta: 0.0006423789429420168
        K_se: 0.00043266471247089606
        tau_se: 0.010422176442440582
        theta_se: 0.009553149568204508
        rmse: 0.0019884690609433854
        r2: 0.9995151113700469
        n_samples: 198
        nfev: 3
        model: lag_delay
      pos_4:
        K: 0.20115978762182124
        tau: 0.10365671428820589
        theta: 6.60452020335308e-24
        K_se: 0.00040482523179372266
        tau_se: 0.009585203108361428
        theta_se: 0.008766389600301037
        rmse: 0.0018366444873151486
        r2: 0.9995845195996226
        n_samples: 197
        nfev: 2
        model: lag_delay
      neg_4:
        K: 0.19982089833686667
        tau: 0.09512554461501786
        theta: 0.004418623087032357
        K_se: 0.00042054932358372583
        tau_se: 0.01054383846578506
        theta_se: 0.009745069326612045
        rmse: 0.0019760922652802995
        r2: 0.9995197005881385
        n_samples: 198
        nfev: 5
        model: lag_delay
  controller:
    order: 1
    b0: 0.9524093898882134
    omega_cl: 10.168478675187778
    k_eso: 2.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.54498
    deadband_neg: 0.41429999999999984
    deadband_stop_pos: 0.54498
    deadband_stop_neg: 0.41429999999999984
    g: 0.1
  warnings:
  - identified delay 0.001 s (standard error 0.004 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2
    nrmse: 0.13651514627564948
    nrmse_worst: 0.147411327850947
    hfr: 0.008923165909107604
    saturation: 0.0
    nrmse_nominal: 0.1392009222423893
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.20021941045274402
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.011278889938333361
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
