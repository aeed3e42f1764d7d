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
    d_pos: 0.3972365338526344
    d_neg: 0.3950125883127238
    delay_shift_samples: 77
    d_stop_pos: 0.3972365338526344
    d_stop_neg: 0.3950125883127238
    fits:
      start_pos:
        d_hat: 0.3963
        rmse: 0.0019418006668836258
        n_samples: 1064
      stop_pos:
        d_hat: 0.40364999999999995
        rmse: 0.002122236171455349
        n_samples: 483
      start_neg:
        d_hat: 0.39704999999999996
        rmse: 0.0019793436612771625
        n_samples: 1069
      stop_neg:
        d_hat: 0.40080000000000005
        rmse: 0.001992509338897165
        n_samples: 504
    flow_lines:
      neg:
        d_hat: 0.3904984837448964
        d_se: 0.004912022538965734
        K: 0.2917374647668758
        K_se: 0.0025751986079151174
        n_levels: 2
      pos:
        d_hat: 0.39943387177981243
        d_se: 0.005054760995895845
        K: 0.29688528266000747
        K_se: 0.0029386173620195395
        n_levels: 2
  plant:
    K: 0.293973545694819
    tau: 0.766549971888053
    theta: 9.999999999999999e-11
    K_se: 0.0019367573435407667
    tau_se: 0.009583662834449237
    theta_se: 0.003003999742271094
    fits:
      pos:
        K: 0.29645396823595077
        tau: 0.7702604639409855
        theta: 1.0e-10
        K_se: 0.0041602381879634704
        tau_se: 0.031062276512498186
        theta_se: 0.008345254685937923
        rmse: 0.0020420670430821384
        r2: 0.999509975441113
        n_samples: 198
        nfev: 1
        model: lag_delay
      neg:
        K: 0.29375503297723254
        tau: 0.7489491355664426
        theta: 1.0e-10
        K_se: 0.0037297590920136285
        tau_se: 0.028050529698543512
        theta_se: 0.0078113734702596645
        rmse: 0.0019255359450597606
        r2: 0.9995670860728351
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.29943493270061977
        tau: 0.7866308035166201
        theta: 1.0e-10
        K_se: 0.004179308921379051
        tau_se: 0.03109554435339327
        theta_se: 0.008188427319615506
        rmse: 0.002007937659565584
        r2: 0.9995348135265298
        n_samples: 199
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.29474835314523984
        tau: 0.7608833874918477
        theta: 1.0e-10
        K_se: 0.0035274330997318764
        tau_se: 0.02646615662542531
        theta_se: 0.007223115070913315
        rmse: 0.0017700808786947698
        r2: 0.9996318053437218
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_3:
        K: 0.29789947586607657
        tau: 0.7743282225901634
        theta: 1.0e-10
        K_se: 0.004290748180229578
        tau_se: 0.031590074868090456
        theta_se: 0.008309285822565883
        rmse: 0.002017750802981478
        r2: 0.9995093033179271
        n_samples: 196
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.29301809305885895
        tau: 0.7505832351502059
        theta: 1.0e-10
        K_se: 0.00380384826662548
        tau_se: 0.028824085551893926
        theta_se: 0.008060941318920805
        rmse: 0.0019886589108655006
        r2: 0.9995413605252732
        n_samples: 199
        nfev: 1
        model: lag_delay
      pos_4:
        K: 0.3031259558052566
        tau: 0.7694330461834177
        theta: 1.0e-10
        K_se: 0.001818101599422086
        tau_se: 0.02307322539150173
        theta_se: 0.011451740163112676
        rmse: 0.0021247250365268454
        r2: 0.9994720242257097
        n_samples: 323
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.304626185388516
        tau: 0.772376471802793
        theta: 1.0e-10
        K_se: 0.001778707824918634
        tau_se: 0.022170385159333603
        theta_se: 0.010853948100550402
        rmse: 0.0020078341578034986
        r2: 0.9995203666736666
        n_samples: 320
        nfev: 1
        model: lag_delay
  controller:
    order: 2
    b0: 0.3224855649597475
    omega_cl: 1.1232642077588664
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.4866147539694771
    deadband_neg: 0.4838904206830866
    deadband_stop_pos: 0.4866147539694771
    deadband_stop_neg: 0.4838904206830866
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.003 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.38358619949500555
    nrmse_worst: 0.4011973797850422
    hfr: 0.008342489665284319
    saturation: 0.0
    nrmse_nominal: 0.38502218597942434
    rule_nrmse: .nan
    n_candidates: 777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.38350212833580394
      omega_cl: 1.9883756838666156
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
