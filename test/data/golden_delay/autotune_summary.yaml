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
    d_stop_pos: 0.5073
    d_stop_neg: 0.5149499999999999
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
  plant:
    K: 0.14803220821017626
    tau: 0.10135086077149906
    theta: 0.1855812826589257
    K_se: 0.00021789596369248151
    tau_se: 0.009121010886676556
    theta_se: 0.008579440755316914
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
  controller:
    order: 1
    b0: 0.20724509149424675
    omega_cl: 4.326748710922226
    k_eso: 3.0
    half_gain: true
    input_delay: 19
    deadband_pos: 0.5940000000000001
    deadband_neg: 0.5940000000000001
    deadband_stop_pos: 0.55803
    deadband_stop_neg: 0.566445
    g: 0.1
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.20924951168824787
    nrmse_worst: 0.2338408088911047
    hfr: 0.008184174955050473
    saturation: 0.0
    nrmse_nominal: 0.21505549469607818
    rule_nrmse: 0.3273965491022511
    n_candidates: 2027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14803220821017626
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 19
    uncertainty:
      K_rel: 0.05
      theta: 0.02573832226595074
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
