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
    d_pos: 0.39831678693127376
    d_neg: 0.3993825517021279
    delay_shift_samples: 0
    lag_samples: 78.86766462186358
    d_stop_pos: 0.39831678693127376
    d_stop_neg: 0.3993825517021279
    fits:
      start_pos:
        d_hat: 0.40015
        d_se: 0.003558738862049452
        rmse: 0.0020176383373724555
        n_samples: 1674
      stop_pos:
        d_hat: 0.39835000000000004
        d_se: 0.0031378127600866163
        rmse: 0.0020043395292914656
        n_samples: 694
      start_neg:
        d_hat: 0.40049999999999975
        d_se: 0.0036735368898575147
        rmse: 0.0020093521543293673
        n_samples: 1704
      stop_neg:
        d_hat: 0.3997499999999998
        d_se: 0.004056196982551006
        rmse: 0.0019286580989352957
        n_samples: 680
    se:
      start_pos: 0.0016832145385345203
      start_neg: 0.0016902896877260495
      stop_pos: 0.0016832145385345203
      stop_neg: 0.0016902896877260495
    flow_lines:
      neg:
        d_hat: 0.3990824294864807
        d_se: 0.001903793142860565
        K: 0.2982150363717879
        K_se: 0.0008682080452708794
        n_levels: 4
      pos:
        d_hat: 0.3977884924971483
        d_se: 0.0019104147659707222
        K: 0.2981237897750964
        K_se: 0.0008659085150610016
        n_levels: 4
  plant:
    K: 0.2981692920758452
    tau: 0.7886766462186359
    theta: 1.0e-10
    K_se: 0.0006131011724561565
    tau_se: 0.008252869481386566
    theta_se: 0.0026261997722562065
    lag_sum_se: 0.006070412567158121
    split_resolved: true
    fits:
      pos:
        K: 0.305819275044865
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0008441642334598733
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.001918270752306108
        r2: 0.9995977613150454
        n_samples: 322
        nfev: 1
        model: lag_delay
      neg:
        K: 0.30523823031634073
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0008454165794733148
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.001982298594569297
        r2: 0.9995653151520693
        n_samples: 321
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.2995369554705177
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0011167126052292523
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.0019303481917884975
        r2: 0.9995793503432084
        n_samples: 197
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.2990071102074315
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.001111681613618055
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.0019097921473933848
        r2: 0.9995930124831203
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_3:
        K: 0.3003034823919363
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0010844888805508933
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.0019016695957376803
        r2: 0.9996077957774046
        n_samples: 211
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.2997296149708925
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0010947789489354199
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.001907174247844831
        r2: 0.9995873306918271
        n_samples: 207
        nfev: 1
        model: lag_delay
      pos_4:
        K: 0.30000579669264976
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0010610376574170675
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.001947751383866862
        r2: 0.9995800397137978
        n_samples: 221
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.3010742410122538
        tau: 0.7886766462186359
        theta: 1.0e-10
        K_se: 0.0010654664333341638
        tau_se: 0.008252869481386566
        theta_se: 0.0026261997722562065
        rmse: 0.0019379572753293153
        r2: 0.9995801210254596
        n_samples: 221
        nfev: 1
        model: lag_delay
  controller:
    order: 2
    b0: 0.3179116435708547
    omega_cl: 1.1106085667961274
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.4879380639908103
    deadband_neg: 0.4892436258351066
    deadband_stop_pos: 0.4879380639908103
    deadband_stop_neg: 0.4892436258351066
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings:
  - identified delay 0.000 s (standard error 0.003 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.38329692407137966
    nrmse_worst: 0.4035853943654298
    hfr: 0.008476140279104517
    saturation: 0.0
    nrmse_nominal: 0.38415966133080404
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.37806278847666946
      omega_cl: 1.9659729681206346
      k_eso: 3.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.01
      lag_sum: 0.018211237701474363
      deadband_rel: 0.01
      hysteresis_rel: 0.02
  tuner_parameters:
    rule: delay_aware
    fit_delay: true
    search: true
    g: 0.1
    Ts: 0.01
validation: {}
