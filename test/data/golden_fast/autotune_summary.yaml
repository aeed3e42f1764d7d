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
    d_pos: 0.3871559938838826
    d_neg: 0.38737257395666863
    delay_shift_samples: 8
    d_stop_pos: 0.3871559938838826
    d_stop_neg: 0.38737257395666863
    fits:
      start_pos:
        d_hat: 0.38625
        rmse: 0.0019175307604915297
        n_samples: 1159
      stop_pos:
        d_hat: 0.3999
        rmse: 0.002105016206598571
        n_samples: 527
      start_neg:
        d_hat: 0.38715
        rmse: 0.0019878101219121787
        n_samples: 1157
      stop_neg:
        d_hat: 0.3979499999999999
        rmse: 0.001995418119399577
        n_samples: 531
    flow_lines:
      neg:
        d_hat: 0.3873833637968077
        d_se: 0.0007265813930787973
        K: 0.1480883664763993
        K_se: 0.0001762737816307087
        n_levels: 2
      pos:
        d_hat: 0.38720180394704495
        d_se: 0.0007420475785361864
        K: 0.14787531760608086
        K_se: 0.0001708846640515881
        n_levels: 2
  plant:
    K: 0.14797853557177684
    tau: 0.0752504774383554
    theta: 0.0
    K_se: 0.0001226946854144549
    tau_se: 0.0013496847866938267
    theta_se: .nan
    fits:
      pos:
        K: 0.14813970993186348
        tau: 0.0776096156020299
        theta: 0.0
        K_se: 0.000237737045950761
        tau_se: 0.0033677977784660786
        theta_se: .nan
        rmse: 0.001874001845652579
        r2: 0.9995157016974612
        n_samples: 250
        nfev: 4
        model: lag
      neg:
        K: 0.14821354887623803
        tau: 0.07950295673685266
        theta: 0.0
        K_se: 0.0002549807665951854
        tau_se: 0.003608062764621268
        theta_se: .nan
        rmse: 0.002002503835408325
        r2: 0.9994469769487774
        n_samples: 250
        nfev: 4
        model: lag
      pos_2:
        K: 0.14768409298840895
        tau: 0.07666115026275826
        theta: 0.0
        K_se: 0.0002541148695825796
        tau_se: 0.003612018509019147
        theta_se: .nan
        rmse: 0.0020068090928102786
        r2: 0.9994403041644027
        n_samples: 250
        nfev: 3
        model: lag
      neg_2:
        K: 0.1482465230754272
        tau: 0.07350450300812113
        theta: 0.0
        K_se: 0.00024211678697212837
        tau_se: 0.0034319032405998296
        theta_se: .nan
        rmse: 0.0019238081597631636
        r2: 0.999488932656665
        n_samples: 250
        nfev: 4
        model: lag
      pos_3:
        K: 0.14782359884283242
        tau: 0.07038141427933162
        theta: 0.0
        K_se: 0.00023382193712102986
        tau_se: 0.0033271328194345567
        theta_se: .nan
        rmse: 0.0018691233755127148
        r2: 0.9995156004249031
        n_samples: 250
        nfev: 4
        model: lag
      neg_3:
        K: 0.14797164886744124
        tau: 0.07282693799993886
        theta: 0.0
        K_se: 0.0002533568873164395
        tau_se: 0.003598679832868657
        theta_se: .nan
        rmse: 0.0020157585352000395
        r2: 0.9994368916417394
        n_samples: 250
        nfev: 4
        model: lag
      pos_4:
        K: 0.14796515648875644
        tau: 0.07828806147676783
        theta: 0.0
        K_se: 0.00017493150665211148
        tau_se: 0.00623918338460298
        theta_se: .nan
        rmse: 0.0021013819476848644
        r2: 0.9993934450776151
        n_samples: 500
        nfev: 4
        model: lag
      neg_4:
        K: 0.14843886522516372
        tau: 0.07711556333892336
        theta: 0.0
        K_se: 0.00016463097944427937
        tau_se: 0.005854482252282638
        theta_se: .nan
        rmse: 0.001979791427785975
        r2: 0.9994651193672153
        n_samples: 500
        nfev: 4
        model: lag
  controller:
    order: 1
    b0: 0.7039085094785611
    omega_cl: 6.240251469155714
    k_eso: 5.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.47426609250775614
    deadband_neg: 0.47453140309691905
    deadband_stop_pos: 0.47426609250775614
    deadband_stop_neg: 0.47453140309691905
    g: 0.1
  warnings:
  - 'step in direction +1 and 2 more: delay and lag not separable (delay fit theta
    0.069 s, tau 0.0057 s); used the lag-only fit for every step, tau 0.075 s'
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.09353290825401706
    nrmse_worst: 0.10321440615283718
    hfr: 0.00891847098952512
    saturation: 0.0
    nrmse_nominal: 0.09403886992058923
    rule_nrmse: 0.16932540536086996
    n_candidates: 777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14797853557177684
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
