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
    d_pos: 0.5398499999999999
    d_neg: 0.5398499999999999
    delay_shift_samples: 29
    d_stop_pos: 0.4998808529006872
    d_stop_neg: 0.4991752909097207
    fits:
      start_pos:
        d_hat: 0.5398499999999999
        d_se: 0.00038266009269347665
        rmse: 0.00201648508700125
        n_samples: 1929
      stop_pos:
        d_hat: 0.4950000000000001
        d_se: 0.004247527028897744
        rmse: 0.0019588251005552243
        n_samples: 694
      start_neg:
        d_hat: 0.5398499999999999
        d_se: 0.00038266009269347665
        rmse: 0.0019990509445899167
        n_samples: 1932
      stop_neg:
        d_hat: 0.5077499999999999
        d_se: 0.005165911251362104
        rmse: 0.0018471727619311397
        n_samples: 710
    se:
      start_pos: 0.00038266009269347665
      start_neg: 0.00038266009269347665
      stop_pos: 0.0006421317246275943
      stop_neg: 0.0006520144166186272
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
    deadband_pos: 0.593835
    deadband_neg: 0.593835
    deadband_stop_pos: 0.5498689381907559
    deadband_stop_neg: 0.5490928200006928
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.16536102011963458
    nrmse_worst: 0.18358478452784674
    hfr: 0.00887936231461553
    saturation: 0.0
    nrmse_nominal: 0.16647174466833092
    rule_nrmse: 0.3013080688888113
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
