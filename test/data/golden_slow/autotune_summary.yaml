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
    d_pos: 0.39678424828157494
    d_neg: 0.3968772367758797
    delay_shift_samples: 78
    d_stop_pos: 0.39678424828157494
    d_stop_neg: 0.3968772367758797
    fits:
      start_pos:
        d_hat: 0.39655
        d_se: 0.0018367684449287502
        rmse: 0.002028772770925606
        n_samples: 1596
      stop_pos:
        d_hat: 0.3952
        d_se: 0.0017602364263900605
        rmse: 0.002048680020196286
        n_samples: 616
      start_neg:
        d_hat: 0.3968999999999997
        d_se: 0.0019515664727367988
        rmse: 0.002015738411723304
        n_samples: 1626
      stop_neg:
        d_hat: 0.39629999999999976
        d_se: 0.0018750344541981375
        rmse: 0.0019526942944050267
        n_samples: 602
    se:
      start_pos: 0.0017258308337968688
      start_neg: 0.0018222875032885707
      stop_pos: 0.0017258308337968688
      stop_neg: 0.0018222875032885707
    flow_lines:
      neg:
        d_hat: 0.39672229997123953
        d_se: 0.005091476678149437
        K: 0.2967056570056
        K_se: 0.002802177257136391
        n_levels: 4
      pos:
        d_hat: 0.3985495830546229
        d_se: 0.005042312303537112
        K: 0.2970581845742364
        K_se: 0.0028856572894307695
        n_levels: 4
  plant:
    K: 0.29687674787664936
    tau: 0.779669834990815
    theta: 0.0019044300818112023
    K_se: 0.0020103034934191508
    tau_se: 0.009291125262243564
    theta_se: 0.0030338824535399733
    fits:
      pos:
        K: 0.304198947802249
        tau: 0.7738002008551488
        theta: 1.0e-10
        K_se: 0.0016979039869005868
        tau_se: 0.02135505243269413
        theta_se: 0.010507519076261818
        rmse: 0.0019478897613147033
        r2: 0.9995543665445004
        n_samples: 322
        nfev: 1
        model: lag_delay
      neg:
        K: 0.3053365222905817
        tau: 0.7883933186270747
        theta: 5.7256408025154884e-24
        K_se: 0.0017857520894526495
        tau_se: 0.022186231825170613
        theta_se: 0.010687906976491428
        rmse: 0.0019694435386696614
        r2: 0.9995395290274087
        n_samples: 321
        nfev: 2
        model: lag_delay
      pos_2:
        K: 0.29835158381519583
        tau: 0.7813545425451581
        theta: 1.0e-10
        K_se: 0.004167015747439524
        tau_se: 0.030804188382016023
        theta_se: 0.008066240909212543
        rmse: 0.0019603442939544824
        r2: 0.9995416868059871
        n_samples: 197
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.2962865300208591
        tau: 0.7729431729284595
        theta: 1.0e-10
        K_se: 0.003769721913452576
        tau_se: 0.028170075823418347
        theta_se: 0.007534407659528375
        rmse: 0.0018388117594148653
        r2: 0.999601030171727
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_3:
        K: 0.30149486268854064
        tau: 0.7946712540793893
        theta: 1.0e-10
        K_se: 0.003686371480957613
        tau_se: 0.02883424757649024
        theta_se: 0.008138012458171773
        rmse: 0.0019366136488219185
        r2: 0.9995693224480414
        n_samples: 211
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.2975943326271231
        tau: 0.7614704811707154
        theta: 0.013466232422907724
        K_se: 0.003639813320075968
        tau_se: 0.028067129541413004
        theta_se: 0.00806750597388538
        rmse: 0.0019123799186751955
        r2: 0.9995622553053563
        n_samples: 207
        nfev: 4
        model: lag_delay
      pos_4:
        K: 0.2966836852330763
        tau: 0.7688519940667362
        theta: 1.0e-10
        K_se: 0.0033479737588570768
        tau_se: 0.027853218330923815
        theta_se: 0.008725574684384068
        rmse: 0.0020086772574850744
        r2: 0.9995252270046647
        n_samples: 221
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.30256529811409133
        tau: 0.7959033418587447
        theta: 1.0e-10
        K_se: 0.003418757441845163
        tau_se: 0.02790108349455596
        theta_se: 0.008377688665693732
        rmse: 0.0019127715383989877
        r2: 0.9995657437033854
        n_samples: 221
        nfev: 1
        model: lag_delay
  controller:
    order: 2
    b0: 0.3201901392845296
    omega_cl: 1.1157087289982655
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.48606070414492925
    deadband_neg: 0.4861746150504526
    deadband_stop_pos: 0.48606070414492925
    deadband_stop_neg: 0.4861746150504526
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings:
  - identified delay 0.002 s (standard error 0.003 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.3837560420429949
    nrmse_worst: 0.40140317431630684
    hfr: 0.008295558492770453
    saturation: 0.0
    nrmse_nominal: 0.38527538402582306
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.38077239179087485
      omega_cl: 1.9750011543981447
      k_eso: 3.0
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
