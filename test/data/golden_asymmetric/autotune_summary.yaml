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
    d_pos: 0.4504947158085656
    d_neg: 0.34990909922530655
    delay_shift_samples: 10
    d_stop_pos: 0.4504947158085656
    d_stop_neg: 0.34990909922530655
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
    flow_lines:
      neg:
        d_hat: 0.34989309691618936
        d_se: 0.0009554356064239617
        K: 0.19963111895301533
        K_se: 0.00030968295440791656
        n_levels: 2
      pos:
        d_hat: 0.45059970122809223
        d_se: 0.0007872518667683154
        K: 0.20014660802251885
        K_se: 0.00029850036305241684
        n_levels: 2
  plant:
    K: 0.19989833851817052
    tau: 0.0945883577710906
    theta: 0.0034309669440857208
    K_se: 0.00021491625277021524
    tau_se: 0.004165053093368806
    theta_se: 0.0038705606982043787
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
      pos_4:
        K: 0.19990086868921095
        tau: 0.09620000494793399
        theta: 1.0e-10
        K_se: 0.00026256969741537983
        tau_se: 0.018161986850232018
        theta_se: 0.01804895087259672
        rmse: 0.0019463774334689669
        r2: 0.9995112813090311
        n_samples: 383
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.20048642976109174
        tau: 0.08017990740952995
        theta: 0.017320234345719675
        K_se: 0.00026148663336595035
        tau_se: 0.01957197264254176
        theta_se: 0.01950015057528173
        rmse: 0.0019660919542933276
        r2: 0.999502576730971
        n_samples: 382
        nfev: 5
        model: lag_delay
  controller:
    order: 1
    b0: 0.9508821057721234
    omega_cl: 7.965793368643143
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.5293312910750645
    deadband_neg: 0.4111431915897351
    deadband_stop_pos: 0.5293312910750645
    deadband_stop_neg: 0.4111431915897351
    g: 0.1
  warnings:
  - identified delay 0.003 s (standard error 0.004 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.13592656387201754
    nrmse_worst: 0.14793733850697469
    hfr: 0.0082964094635001
    saturation: 0.0
    nrmse_nominal: 0.13706450532631495
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.19989833851817052
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.011611682094613137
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
