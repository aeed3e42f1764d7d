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
    d_pos: 0.3977246377283196
    d_neg: 0.3977236305414582
    delay_shift_samples: 77
    d_stop_pos: 0.3977246377283196
    d_stop_neg: 0.3977236305414582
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
        rmse: 0.0019896538979605567
        n_samples: 1060
      stop_neg:
        d_hat: 0.4025999999999999
        rmse: 0.0019978986457816384
        n_samples: 486
    flow_lines:
      neg:
        d_hat: 0.39930886024232953
        d_se: 0.005062314885557209
        K: 0.29651949122488797
        K_se: 0.0029210742845040033
        n_levels: 2
      pos:
        d_hat: 0.40090335519129383
        d_se: 0.004929327611323015
        K: 0.2974034923943164
        K_se: 0.0030201901933498195
        n_levels: 2
  plant:
    K: 0.29694674844961466
    tau: 0.7710278649394026
    theta: 9.873068463689591e-05
    K_se: 0.002099677434721779
    tau_se: 0.009925808512794489
    theta_se: 0.003130153710047245
    fits:
      pos:
        K: 0.2994754611360197
        tau: 0.7822979116621598
        theta: 1.0e-10
        K_se: 0.004381718309017585
        tau_se: 0.03227331539632561
        theta_se: 0.008437700329120144
        rmse: 0.0020568538549319217
        r2: 0.9994978434940291
        n_samples: 197
        nfev: 1
        model: lag_delay
      neg:
        K: 0.3027275540468135
        tau: 0.8055699087735064
        theta: 1.0e-10
        K_se: 0.004476768337004244
        tau_se: 0.03286813591607007
        theta_se: 0.008330323377790248
        rmse: 0.0020261741120479668
        r2: 0.9995174471690516
        n_samples: 198
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.29888370378481677
        tau: 0.783527092062412
        theta: 1.0e-10
        K_se: 0.00418659483481019
        tau_se: 0.031048830623994453
        theta_se: 0.008159559335079905
        rmse: 0.0019925911701335177
        r2: 0.9995344070882389
        n_samples: 198
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.296101680255345
        tau: 0.7663498373075587
        theta: 0.0006750210683793757
        K_se: 0.004053502066226866
        tau_se: 0.03027995692144531
        theta_se: 0.008184618521615943
        rmse: 0.002005755750154313
        r2: 0.9995290214364071
        n_samples: 198
        nfev: 3
        model: lag_delay
      pos_3:
        K: 0.2963226447123691
        tau: 0.7676001600737651
        theta: 1.0e-10
        K_se: 0.004446319994295691
        tau_se: 0.03320427518188856
        theta_se: 0.008960511721637022
        rmse: 0.0021961466021824935
        r2: 0.999434042721183
        n_samples: 198
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.2950211158934886
        tau: 0.7605622285155397
        theta: 1.0e-10
        K_se: 0.0040593545509358155
        tau_se: 0.03028074520455252
        theta_se: 0.00821009121378562
        rmse: 0.002004969328191124
        r2: 0.9995216583083077
        n_samples: 197
        nfev: 1
        model: lag_delay
      pos_4:
        K: 0.3025761714047079
        tau: 0.7564713250506855
        theta: 1.0e-10
        K_se: 0.0016261520471207978
        tau_se: 0.0207658283969
        theta_se: 0.010470422083650961
        rmse: 0.0019521364907968423
        r2: 0.9995559268358282
        n_samples: 323
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.30328800984642174
        tau: 0.7697208911930202
        theta: 1.0e-10
        K_se: 0.0018261573538249374
        tau_se: 0.02344221256756075
        theta_se: 0.011746950985209177
        rmse: 0.0021940511841277766
        r2: 0.9994509290405926
        n_samples: 326
        nfev: 1
        model: lag_delay
  controller:
    order: 2
    b0: 0.323855294532257
    omega_cl: 1.1206686416466538
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.48721268121719147
    deadband_neg: 0.48721144741328626
    deadband_stop_pos: 0.48721268121719147
    deadband_stop_neg: 0.48721144741328626
    g: 0.1
  warnings:
  - identified delay 0.000 s (standard error 0.003 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.38342012452577784
    nrmse_worst: 0.4002533388663345
    hfr: 0.008870184257568811
    saturation: 0.0
    nrmse_nominal: 0.3846619809621108
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 2
      b0: 0.38513102048906184
      omega_cl: 1.9837810742389408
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
