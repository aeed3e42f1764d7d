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
    d_pos: 0.44865
    d_neg: 0.35009999999999997
    delay_shift_samples: 10
    d_stop_pos: 0.44865
    d_stop_neg: 0.35009999999999997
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
        d_hat: 0.35009999999999997
        rmse: 0.0020034501801995904
        n_samples: 846
      stop_neg:
        d_hat: 0.35685000000000006
        rmse: 0.0019829084440182586
        n_samples: 503
  plant:
    K: 0.1999459708381444
    tau: 0.09521771210307144
    theta: 0.0030051881656599456
    K_se: 0.00017640993800860906
    tau_se: 0.004385185290897107
    theta_se: 0.0040472021064892625
    fits:
      pos:
        K: 0.2001524642024552
        tau: 0.10044543884580225
        theta: 1.0e-10
        K_se: 0.0004478327502872527
        tau_se: 0.010667022320749736
        theta_se: 0.009775290089162945
        rmse: 0.0020160987825996943
        r2: 0.9994850746764543
        n_samples: 195
        nfev: 1
        model: lag_delay
      neg:
        K: 0.1998693079151975
        tau: 0.09823559584173014
        theta: 1.0e-10
        K_se: 0.0004579341815831566
        tau_se: 0.011053926167810051
        theta_se: 0.010156226466143963
        rmse: 0.0020777801659509726
        r2: 0.9994517658267126
        n_samples: 195
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.2001756120423983
        tau: 0.10064312418902657
        theta: 0.00036437492468875703
        K_se: 0.0004175249249300063
        tau_se: 0.010090014573885338
        theta_se: 0.009260677524941965
        rmse: 0.0019138009574477528
        r2: 0.9995450505682224
        n_samples: 197
        nfev: 3
        model: lag_delay
      neg_2:
        K: 0.19965567589277494
        tau: 0.08816503447333668
        theta: 0.007899715882166406
        K_se: 0.0004234391600420151
        tau_se: 0.011033465555254746
        theta_se: 0.010272890387053354
        rmse: 0.0020313570233020085
        r2: 0.99949319273231
        n_samples: 198
        nfev: 4
        model: lag_delay
      pos_3:
        K: 0.1999990593824587
        tau: 0.0871891088059219
        theta: 0.010373046095731185
        K_se: 0.0004097946741363371
        tau_se: 0.010699790909157816
        theta_se: 0.009969603001087938
        rmse: 0.0019680576416685786
        r2: 0.999525431562288
        n_samples: 198
        nfev: 3
        model: lag_delay
      neg_3:
        K: 0.19981320592769772
        tau: 0.09571763665075554
        theta: 6.565746112139657e-24
        K_se: 0.0004423735721939492
        tau_se: 0.011003984409051088
        theta_se: 0.010156807323374572
        rmse: 0.0020635942168193418
        r2: 0.999470281245007
        n_samples: 197
        nfev: 2
        model: lag_delay
  controller:
    order: 1
    b0: 0.9511086845473915
    omega_cl: 7.965793368643143
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.5271637499999999
    deadband_neg: 0.4113674999999999
    deadband_stop_pos: 0.5271637499999999
    deadband_stop_neg: 0.4113674999999999
    g: 0.1
  warnings:
  - identified delay 0.003 s (standard error 0.004 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.13645254860533457
    nrmse_worst: 0.14878696284649828
    hfr: 0.008346203067820511
    saturation: 0.0
    nrmse_nominal: 0.13781293289895485
    rule_nrmse: .nan
    n_candidates: 1027
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.1999459708381444
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.012141606319467788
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
