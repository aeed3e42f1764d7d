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
    d_pos: 0.45016100394144454
    d_neg: 0.3503303509326162
    delay_shift_samples: 10
    d_stop_pos: 0.45016100394144454
    d_stop_neg: 0.3503303509326162
    fits:
      start_pos:
        d_hat: 0.44865
        rmse: 0.0019878599654628076
        n_samples: 1475
      stop_pos:
        d_hat: 0.45375
        rmse: 0.0019301750051923738
        n_samples: 476
      start_neg:
        d_hat: 0.34964999999999996
        rmse: 0.002002944327878964
        n_samples: 844
    flow_lines:
      neg:
        d_hat: 0.35038795332633055
        d_se: 0.0009602132915017699
        K: 0.1997283658468217
        K_se: 0.00029200823680895316
        n_levels: 2
      pos:
        d_hat: 0.4502494385005763
        d_se: 0.000798347829376643
        K: 0.20010541403963317
        K_se: 0.00028640928046691846
        n_levels: 2
  plant:
    K: 0.1999205393461618
    tau: 0.09730368957054493
    theta: 0.0011570674921094807
    K_se: 0.000204472733849542
    tau_se: 0.003968658902660894
    theta_se: 0.0036762705277873058
    fits:
      pos:
        K: 0.20042688458597524
        tau: 0.10470072726154794
        theta: 1.283422419164307e-23
        K_se: 0.00041425697093970315
        tau_se: 0.009869280022963205
        theta_se: 0.009023294305797033
        rmse: 0.0018904291716082952
        r2: 0.9995602636361077
        n_samples: 198
        nfev: 2
        model: lag_delay
      neg:
        K: 0.19950599754727913
        tau: 0.09424415777029613
        theta: 1.0e-10
        K_se: 0.0003885637678412563
        tau_se: 0.009837975307876858
        theta_se: 0.00910294269626248
        rmse: 0.0018389007799761417
        r2: 0.9995827234969475
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.20012494884417154
        tau: 0.09730271958276483
        theta: 1.0e-10
        K_se: 0.00041234509859084246
        tau_se: 0.010231977224442655
        theta_se: 0.009435090508579968
        rmse: 0.001930930547137144
        r2: 0.9995418761658914
        n_samples: 198
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.19970228190061992
        tau: 0.09555205934854327
        theta: 7.018110509629594e-24
        K_se: 0.00044969511119875204
        tau_se: 0.011114291358614133
        theta_se: 0.010252097738747667
        rmse: 0.002079345278361667
        r2: 0.9994559557583456
        n_samples: 196
        nfev: 2
        model: lag_delay
      pos_3:
        K: 0.1997758054282358
        tau: 0.09714343211581732
        theta: 0.0010029886989592798
        K_se: 0.0003912500544946905
        tau_se: 0.009803400108289409
        theta_se: 0.009048860830953584
        rmse: 0.001848576003936806
        r2: 0.9995833564707088
        n_samples: 199
        nfev: 4
        model: lag_delay
      neg_3:
        K: 0.2002029660431532
        tau: 0.09925038842594579
        theta: 1.0e-10
        K_se: 0.0004094474163634612
        tau_se: 0.010049146532850843
        theta_se: 0.009246002871262898
        rmse: 0.001904437620906342
        r2: 0.9995537007602281
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_4:
        K: 0.20005112164671146
        tau: 0.09187811830459702
        theta: 0.013932002316063605
        K_se: 0.00027786320435912635
        tau_se: 0.01971110476088748
        theta_se: 0.01961061366315234
        rmse: 0.002079740257725259
        r2: 0.999449428663164
        n_samples: 385
        nfev: 5
        model: lag_delay
      neg_4:
        K: 0.200148989800705
        tau: 0.08301046885616291
        theta: 0.015577936968941481
        K_se: 0.0002801282531488718
        tau_se: 0.020567846287758675
        theta_se: 0.020480831200488096
        rmse: 0.0020891666070932233
        r2: 0.9994335941908836
        n_samples: 381
        nfev: 4
        model: lag_delay
  controller:
    order: 1
    b0: 0.9509877113025482
    omega_cl: 7.965793368643143
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.5289391796311973
    deadband_neg: 0.411638162345824
    deadband_stop_pos: 0.5289391796311973
    deadband_stop_neg: 0.411638162345824
    g: 0.1
  warnings:
  - identified delay 0.001 s (standard error 0.004 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.13648069018188072
    nrmse_worst: 0.1485402043398626
    hfr: 0.008382736953003189
    saturation: 0.0
    nrmse_nominal: 0.13779479343998188
    rule_nrmse: .nan
    n_candidates: 777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.1999205393461618
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.011028811583361917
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
