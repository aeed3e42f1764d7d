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
    d_pos: 0.39627778872259617
    d_neg: 0.39859273175047305
    delay_shift_samples: 77
    d_stop_pos: 0.39627778872259617
    d_stop_neg: 0.39859273175047305
    fits:
      start_pos:
        d_hat: 0.39670000000000005
        rmse: 0.0020283836911999613
        n_samples: 1597
      stop_pos:
        d_hat: 0.39505000000000007
        rmse: 0.002047181192345235
        n_samples: 617
      start_neg:
        d_hat: 0.3970499999999997
        rmse: 0.00201524908441126
        n_samples: 1627
      stop_neg:
        d_hat: 0.39614999999999967
        rmse: 0.0019560374738439293
        n_samples: 603
    flow_lines:
      neg:
        d_hat: 0.4021605847121038
        d_se: 0.005018480084207626
        K: 0.2980451110185348
        K_se: 0.002926012236191283
        n_levels: 4
      pos:
        d_hat: 0.39525787499648246
        d_se: 0.005128976905411719
        K: 0.29486294984802386
        K_se: 0.0028615652191321156
        n_levels: 4
  plant:
    K: 0.2964186001741554
    tau: 0.771014205763156
    theta: 8.822986373791878e-11
    K_se: 0.0020458370721766375
    tau_se: 0.009411515255266817
    theta_se: 0.00312395630092948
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
        K: 0.3029715527239138
        tau: 0.7579560375424375
        theta: 1.0e-10
        K_se: 0.0017292496578501508
        tau_se: 0.02204217540297363
        theta_se: 0.01109388375790062
        rmse: 0.00206949717528407
        r2: 0.9995009525053175
        n_samples: 323
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.2943471422823042
        tau: 0.7558737964903608
        theta: 1.0e-10
        K_se: 0.004066028704369666
        tau_se: 0.030386797251804005
        theta_se: 0.008304350673538623
        rmse: 0.002030740403522917
        r2: 0.9995085954412597
        n_samples: 197
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.3015947043012705
        tau: 0.7983949081783492
        theta: 1.0e-10
        K_se: 0.004327137906770974
        tau_se: 0.03185930253763792
        theta_se: 0.008169938010490046
        rmse: 0.001990527945388659
        r2: 0.9995346102508373
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_3:
        K: 0.29790019983934085
        tau: 0.7687018722807334
        theta: 1.0e-10
        K_se: 0.003774508444658899
        tau_se: 0.029415102865138484
        theta_se: 0.008486880773724368
        rmse: 0.002013379525508407
        r2: 0.9995178820988156
        n_samples: 208
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.30013557317765865
        tau: 0.788929763099512
        theta: 1.0e-10
        K_se: 0.0035668310511129853
        tau_se: 0.028014961058999737
        theta_se: 0.007979590882431853
        rmse: 0.0018937399029232552
        r2: 0.9995856462160223
        n_samples: 211
        nfev: 1
        model: lag_delay
      pos_4:
        K: 0.29870735783793506
        tau: 0.7760832448944966
        theta: 1.0e-10
        K_se: 0.003319803354194944
        tau_se: 0.027305587366541293
        theta_se: 0.00840539596610919
        rmse: 0.0019457097139121123
        r2: 0.9995574967767025
        n_samples: 220
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.2963899447213191
        tau: 0.7570361714184136
        theta: 6.22970398828999e-24
        K_se: 0.00350009727876385
        tau_se: 0.02887547635115992
        theta_se: 0.009105718179544009
        rmse: 0.0021037571185982245
        r2: 0.9994738710834231
        n_samples: 219
        nfev: 2
        model: lag_delay
  controller:
    order: 2
    b0: 0.32328501399562987
    omega_cl: 1.1206765325277295
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.48544029118518023
    deadband_neg: 0.48827609639432945
    deadband_stop_pos: 0.48544029118518023
    deadband_stop_neg: 0.48827609639432945
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.003 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.3834361793231796
    nrmse_worst: 0.40045563816322083
    hfr: 0.008644706050520342
    saturation: 0.0
    nrmse_nominal: 0.3848710113316909
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.3844528388173573
      omega_cl: 1.9837950424896396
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
