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
    d_pos: 0.38674717757396404
    d_neg: 0.38673241344092674
    delay_shift_samples: 7
    d_stop_pos: 0.38674717757396404
    d_stop_neg: 0.38673241344092674
    fits:
      start_pos:
        d_hat: 0.38695
        d_se: 0.003711802899126845
        rmse: 0.0020135113282465744
        n_samples: 1876
      start_neg:
        d_hat: 0.3925500000000004
        d_se: 0.003979664964012301
        rmse: 0.0020243918967306454
        n_samples: 1848
      stop_neg:
        d_hat: 0.3862500000000005
        d_se: 0.004591921112321889
        rmse: 0.0019337738382525214
        n_samples: 670
    se:
      start_pos: 0.0006938896837019911
      start_neg: 0.0007348965951182014
      stop_pos: 0.0006938896837019911
      stop_neg: 0.0007348965951182014
    flow_lines:
      neg:
        d_hat: 0.3865270276882972
        d_se: 0.0007477565770778664
        K: 0.14766196942137466
        K_se: 0.00017421175316395215
        n_levels: 2
      pos:
        d_hat: 0.3867398328429069
        d_se: 0.0007063417368963106
        K: 0.14790464964458017
        K_se: 0.00016867473707595396
        n_levels: 2
  plant:
    K: 0.14778722737177313
    tau: 0.07191596552473908
    theta: 0.0
    K_se: 0.00012118126996262897
    tau_se: 0.0013326290203368966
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
        K: 0.15021564921253175
        tau: 0.07877292695627594
        theta: 0.0
        K_se: 0.00016820824137846413
        tau_se: 0.0059089130120329745
        theta_se: .nan
        rmse: 0.0020197111638953122
        r2: 0.999455875430833
        n_samples: 500
        nfev: 4
        model: lag
      pos_2:
        K: 0.1477561422190379
        tau: 0.07325747685349576
        theta: 0.0
        K_se: 0.00023047010868605233
        tau_se: 0.003277918312562625
        theta_se: .nan
        rmse: 0.0018321413593855162
        r2: 0.9995344925832791
        n_samples: 250
        nfev: 4
        model: lag
      neg_2:
        K: 0.14816975112157943
        tau: 0.06992537620854142
        theta: 0.0
        K_se: 0.0002485551688645786
        tau_se: 0.003529027791400301
        theta_se: .nan
        rmse: 0.0019886396439134702
        r2: 0.9994545848731584
        n_samples: 250
        nfev: 4
        model: lag
      pos_3:
        K: 0.14816271973899314
        tau: 0.07755903314227958
        theta: 0.0
        K_se: 0.0002498168235729249
        tau_se: 0.0035384288837412075
        theta_se: .nan
        rmse: 0.001969417028200329
        r2: 0.9994646853330883
        n_samples: 250
        nfev: 5
        model: lag
      neg_3:
        K: 0.1479446044089198
        tau: 0.07016412888707219
        theta: 0.0
        K_se: 0.00023705129964569596
        tau_se: 0.0033705593000876908
        theta_se: .nan
        rmse: 0.0018957297764125626
        r2: 0.9995031030617774
        n_samples: 250
        nfev: 4
        model: lag
      pos_4:
        K: 0.14789345704008136
        tau: 0.06875645015108958
        theta: 0.0
        K_se: 0.00023768985795768926
        tau_se: 0.0033823240997774722
        theta_se: .nan
        rmse: 0.0019059777864305078
        r2: 0.9994973512101568
        n_samples: 250
        nfev: 4
        model: lag
      neg_4:
        K: 0.1481669409897297
        tau: 0.06770407763602761
        theta: 0.0
        K_se: 0.00025563439075598456
        tau_se: 0.0036321751310193578
        theta_se: .nan
        rmse: 0.0020540038592212666
        r2: 0.9994179697412517
        n_samples: 250
        nfev: 4
        model: lag
  controller:
    order: 1
    b0: 0.4138042366409648
    omega_cl: 7.050429332435452
    k_eso: 2.5
    half_gain: true
    input_delay: 0
    deadband_pos: 0.4737652925281059
    deadband_neg: 0.4737472064651352
    deadband_stop_pos: 0.4737652925281059
    deadband_stop_neg: 0.4737472064651352
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings:
  - 'step in direction +1 and 1 more: delay and lag not separable (delay fit theta
    0.018 s, tau 0.0583 s); used the lag-only fit for every step, tau 0.072 s'
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.09456859981464114
    nrmse_worst: 0.10437377324963609
    hfr: 0.008761255244348547
    saturation: 0.0
    nrmse_nominal: 0.0950883846539246
    rule_nrmse: 0.1689663265529706
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14778722737177313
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
