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
    d_pos: 0.5401499999999999
    d_neg: 0.5401499999999999
    delay_shift_samples: 17
    lag_samples: 12.01049237688888
    d_stop_pos: 0.4998957097518366
    d_stop_neg: 0.49917799918377803
    fits:
      start_pos:
        d_hat: 0.5401499999999999
        d_se: 0.0004209261019628498
        rmse: 0.002016195808353357
        n_samples: 1941
      stop_pos:
        d_hat: 0.49425
        d_se: 0.004898049186476648
        rmse: 0.0019635126160164325
        n_samples: 706
      start_neg:
        d_hat: 0.5401499999999999
        d_se: 0.0004209261019628498
        rmse: 0.0019975042617408024
        n_samples: 1944
      stop_neg:
        d_hat: 0.5080499999999999
        d_se: 0.005204177260631478
        rmse: 0.0018438436260326283
        n_samples: 722
    se:
      start_pos: 0.0004209261019628498
      start_neg: 0.0004209261019628498
      stop_pos: 0.0006439591845000852
      stop_neg: 0.0006520905219752734
    flow_lines:
      neg:
        d_hat: 0.4990364830702405
        d_se: 0.000657270651713409
        K: 0.14483102639828285
        K_se: 0.00015743619431065196
        n_levels: 2
      pos:
        d_hat: 0.4999950125255456
        d_se: 0.00064959781899674
        K: 0.14472134369499823
        K_se: 0.00015732129520739958
        n_levels: 2
  plant:
    K: 0.14477614500806166
    tau: 0.1201049237688888
    theta: 0.16580985088082256
    K_se: 0.0001112835553902179
    tau_se: 0.004942542248025182
    theta_se: 0.004552619127668973
    lag_sum_se: 0.0013647901661873751
    split_resolved: true
    fits:
      pos:
        K: 0.16391336781150895
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.00015374935031065254
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.0018885912971668883
        r2: 0.9996098274160329
        n_samples: 485
        nfev: 4
        model: lag_delay
      neg:
        K: 0.16448156863798785
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.00015566966526256405
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.0021283162717268865
        r2: 0.9994996987416862
        n_samples: 481
        nfev: 4
        model: lag_delay
      pos_2:
        K: 0.14772787929734757
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.0002226340694369331
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.001995392547623731
        r2: 0.9994653079372278
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_2:
        K: 0.14814994957325323
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.0002227655310846623
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.0019898626807390955
        r2: 0.9994712897019162
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_3:
        K: 0.14810468664534762
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.0002227514188668632
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.0020092785503260987
        r2: 0.9994605979179706
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_3:
        K: 0.14825795864361302
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.00022279922029963946
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.002008614892423299
        r2: 0.9994620673698169
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_4:
        K: 0.14792767600539347
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.00022269626276517
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.0020538218246058805
        r2: 0.9994350818889917
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_4:
        K: 0.1479106189826375
        tau: 0.1201049237688888
        theta: 0.16580985088082256
        K_se: 0.00022269095059989925
        tau_se: 0.004942542248025182
        theta_se: 0.004552619127668973
        rmse: 0.001895701980599638
        r2: 0.999518566250008
        n_samples: 250
        nfev: 4
        model: lag_delay
  controller:
    order: 1
    b0: 0.2895522900161233
    omega_cl: 7.050429332435452
    k_eso: 2.5
    half_gain: true
    input_delay: 16
    deadband_pos: 0.5941649999999999
    deadband_neg: 0.5941649999999999
    deadband_stop_pos: 0.5498852807270204
    deadband_stop_neg: 0.5490957991021559
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.16539908588136468
    nrmse_worst: 0.18342763949413085
    hfr: 0.008929258005137978
    saturation: 0.0
    nrmse_nominal: 0.1662191459052575
    rule_nrmse: 0.3010412253663018
    n_candidates: 3777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14477614500806166
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 17
    uncertainty:
      K_rel: 0.05
      theta: 0.01365785738300692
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
