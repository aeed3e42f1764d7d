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
    d_stop_pos: 0.5000483035616929
    d_stop_neg: 0.4984306899952671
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
      stop_pos: 0.0008682653250068539
      stop_neg: 0.0009365691420866617
    flow_lines:
      neg:
        d_hat: 0.4981139636140415
        d_se: 0.000952351304258886
        K: 0.14465908405259076
        K_se: 0.00023529493800512874
        n_levels: 2
      pos:
        d_hat: 0.5002684520164643
        d_se: 0.0008869951415335343
        K: 0.14477356264995786
        K_se: 0.0002364045665344647
        n_levels: 2
  plant:
    K: 0.14471605405267748
    tau: 0.12009785121403349
    theta: 0.1653909021909575
    K_se: 0.00016676957485694635
    tau_se: 0.00500487502098157
    theta_se: 0.0046853397668398114
    fits:
      pos:
        K: 0.16386419262909685
        tau: 0.13492498070877737
        theta: 0.14675316568973878
        K_se: 0.00018919034103745806
        tau_se: 0.018426064067618184
        theta_se: 0.018509521603425495
        rmse: 0.0018680616917258104
        r2: 0.9995759708043263
        n_samples: 485
        nfev: 4
        model: lag_delay
      neg:
        K: 0.16464906839837393
        tau: 0.12137462216233834
        theta: 0.17430708545248302
        K_se: 0.0002161867460671753
        tau_se: 0.021622317037046805
        theta_se: 0.021726657256607527
        rmse: 0.0021220268565566285
        r2: 0.9994486604613939
        n_samples: 481
        nfev: 4
        model: lag_delay
      pos_2:
        K: 0.14765736435766053
        tau: 0.09910235685337887
        theta: 0.18888157780923495
        K_se: 0.00032342251376382984
        tau_se: 0.013698912781419824
        theta_se: 0.012908660233970947
        rmse: 0.001996943103114141
        r2: 0.9994066312708227
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_2:
        K: 0.14797542220608725
        tau: 0.11060563034289264
        theta: 0.17347500360906334
        K_se: 0.0003293122173203623
        tau_se: 0.013269341509222324
        theta_se: 0.012393247142279637
        rmse: 0.001989993694197935
        r2: 0.9994126233897043
        n_samples: 250
        nfev: 3
        model: lag_delay
      pos_3:
        K: 0.14819950119565842
        tau: 0.13423305211538755
        theta: 0.15013745277400078
        K_se: 0.00034694755579696337
        tau_se: 0.012785367180909743
        theta_se: 0.011699869408242525
        rmse: 0.001991118862502936
        r2: 0.9994104945540466
        n_samples: 250
        nfev: 3
        model: lag_delay
      neg_3:
        K: 0.14804559475367512
        tau: 0.12488327392650676
        theta: 0.1566252473752377
        K_se: 0.0003529487438421021
        tau_se: 0.013476450515428886
        theta_se: 0.012438565310487067
        rmse: 0.0020721740095416643
        r2: 0.9993629189784192
        n_samples: 250
        nfev: 5
        model: lag_delay
      pos_4:
        K: 0.14805096975446136
        tau: 0.12226551028161568
        theta: 0.16516967913614125
        K_se: 0.00034147228185669537
        tau_se: 0.013111149311648548
        theta_se: 0.01212337099553827
        rmse: 0.0020067257236509083
        r2: 0.9994011864751169
        n_samples: 250
        nfev: 5
        model: lag_delay
      neg_4:
        K: 0.14795983303256166
        tau: 0.11915203340331379
        theta: 0.16693819549632627
        K_se: 0.00032157467679542296
        tau_se: 0.012510979198190948
        theta_se: 0.011600181897685384
        rmse: 0.0019046690945062933
        r2: 0.9994600954279969
        n_samples: 250
        nfev: 5
        model: lag_delay
  controller:
    order: 1
    b0: 0.28943210810535497
    omega_cl: 7.050429332435452
    k_eso: 2.5
    half_gain: true
    input_delay: 16
    deadband_pos: 0.593835
    deadband_neg: 0.593835
    deadband_stop_pos: 0.5500531339178623
    deadband_stop_neg: 0.5482737589947938
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.16523663072388264
    nrmse_worst: 0.18340417748340127
    hfr: 0.008797022763766817
    saturation: 0.0
    nrmse_nominal: 0.16607397860753828
    rule_nrmse: 0.30090132204769204
    n_candidates: 3777
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14471605405267748
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 17
    uncertainty:
      K_rel: 0.05
      theta: 0.014056019300519435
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
