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
    d_pos: 0.54
    d_neg: 0.54
    delay_shift_samples: 29
    d_stop_pos: 0.5001687502060463
    d_stop_neg: 0.5010828828657381
    fits:
      start_pos:
        d_hat: 0.54
        rmse: 0.001978344939936331
        n_samples: 1926
      stop_pos:
        d_hat: 0.5073
        rmse: 0.0019983489395274967
        n_samples: 609
      start_neg:
        d_hat: 0.54
        rmse: 0.001984958294533141
        n_samples: 1920
      stop_neg:
        d_hat: 0.5149499999999999
        rmse: 0.00199582603376465
        n_samples: 558
    flow_lines:
      neg:
        d_hat: 0.5001399788626114
        d_se: 0.0008605073568411577
        K: 0.1448705916894358
        K_se: 0.00022362844726850624
        n_levels: 2
      pos:
        d_hat: 0.49964006183099235
        d_se: 0.0008985267186209582
        K: 0.14491443039413615
        K_se: 0.00023636822725225828
        n_levels: 2
  plant:
    K: 0.14489129784302382
    tau: 0.10736448244091505
    theta: 0.17911289644324502
    K_se: 0.0001624463496707537
    tau_se: 0.005112151288125565
    theta_se: 0.004815913831335163
    fits:
      pos:
        K: 0.14820621048183974
        tau: 0.10500610968967589
        theta: 0.18049588534778252
        K_se: 0.00032433506860981345
        tau_se: 0.013348061960491604
        theta_se: 0.012520690398504264
        rmse: 0.001981386732588847
        r2: 0.9994200022345627
        n_samples: 250
        nfev: 3
        model: lag_delay
      neg:
        K: 0.1478890660040435
        tau: 0.09814916355901274
        theta: 0.19008243538560565
        K_se: 0.0002941713023639978
        tau_se: 0.012492514559399308
        theta_se: 0.011779523062278984
        rmse: 0.0018196877258208803
        r2: 0.9995079593826081
        n_samples: 250
        nfev: 3
        model: lag_delay
      pos_2:
        K: 0.1480143499572481
        tau: 0.1010229363212513
        theta: 0.18746892983804794
        K_se: 0.0003113775050044987
        tau_se: 0.013037627225901295
        theta_se: 0.012267471032377445
        rmse: 0.0019139651134931135
        r2: 0.9994564845257085
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_2:
        K: 0.1480225941884733
        tau: 0.12025319067392189
        theta: 0.16296636767901343
        K_se: 0.0003454652483887937
        tau_se: 0.013403961995052399
        theta_se: 0.012419072148478245
        rmse: 0.0020459727922726564
        r2: 0.9993774793301307
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_3:
        K: 0.14828633168823044
        tau: 0.12426388587158185
        theta: 0.16261498558549725
        K_se: 0.0003873497275317436
        tau_se: 0.014745362338314543
        theta_se: 0.01361101808223678
        rmse: 0.002267466283536497
        r2: 0.9992384653982351
        n_samples: 250
        nfev: 3
        model: lag_delay
      neg_3:
        K: 0.14833799638479764
        tau: 0.10921749127742285
        theta: 0.17914847822589267
        K_se: 0.0003209111906562857
        tau_se: 0.012935809833256387
        theta_se: 0.012090765556709526
        rmse: 0.0019384903999502584
        r2: 0.9994445982465637
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_4:
        K: 0.1643377936426849
        tau: 0.08785022110533859
        theta: 0.20145910535605221
        K_se: 0.00019364262008098404
        tau_se: 0.022632177693892412
        theta_se: 0.022781377641399685
        rmse: 0.001968952455006893
        r2: 0.9995242883931272
        n_samples: 481
        nfev: 4
        model: lag_delay
      neg_4:
        K: 0.16409016812066096
        tau: 0.10169947399138864
        theta: 0.18225950382759606
        K_se: 0.00018940044954498272
        tau_se: 0.0210008292666278
        theta_se: 0.021143526683133077
        rmse: 0.0019305893655630455
        r2: 0.9995491878478828
        n_samples: 485
        nfev: 4
        model: lag_delay
  controller:
    order: 1
    b0: 0.28978259568604764
    omega_cl: 7.050429332435452
    k_eso: 2.5
    half_gain: true
    input_delay: 17
    deadband_pos: 0.5940000000000001
    deadband_neg: 0.5940000000000001
    deadband_stop_pos: 0.550185625226651
    deadband_stop_neg: 0.551191171152312
    g: 0.1
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.17188964319952782
    nrmse_worst: 0.19165200948032016
    hfr: 0.00831206137603336
    saturation: 0.0
    nrmse_nominal: 0.17377845377835632
    rule_nrmse: 0.3093080062307682
    n_candidates: 3777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14489129784302382
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 18
    uncertainty:
      K_rel: 0.05
      theta: 0.01444774149400549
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
