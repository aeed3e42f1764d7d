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
    d_pos: 0.38681646392986907
    d_neg: 0.3875597634979759
    delay_shift_samples: 0
    lag_samples: 7.208288472792407
    d_stop_pos: 0.38681646392986907
    d_stop_neg: 0.3875597634979759
    fits:
      start_pos:
        d_hat: 0.3871
        d_se: 0.0037883349176655633
        rmse: 0.0020155088268786164
        n_samples: 1883
      start_neg:
        d_hat: 0.3927000000000004
        d_se: 0.004056196982550991
        rmse: 0.0020229905628925742
        n_samples: 1855
      stop_neg:
        d_hat: 0.38640000000000035
        d_se: 0.004898049186476634
        rmse: 0.0019323673558327692
        n_samples: 677
    se:
      start_pos: 0.000583512344978576
      start_neg: 0.0005937875931465102
      stop_pos: 0.000583512344978576
      stop_neg: 0.0005937875931465102
    flow_lines:
      neg:
        d_hat: 0.3874471953786923
        d_se: 0.000600254178685441
        K: 0.14784239393547088
        K_se: 0.0001370656484754006
        n_levels: 2
      pos:
        d_hat: 0.38680957360908735
        d_se: 0.0005905598665441479
        K: 0.14787797036285702
        K_se: 0.00013702621113811326
        n_levels: 2
  plant:
    K: 0.1478601872680301
    tau: 0.07208288472792407
    theta: 1.0e-10
    K_se: 9.690610329107476e-05
    tau_se: 0.005634313551547862
    theta_se: 0.005478480185688321
    lag_sum_se: 0.0012966340122830564
    split_resolved: true
    fits:
      pos:
        K: 0.14798302989260378
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.00013832278828940022
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.0019286002848043096
        r2: 0.999553169084278
        n_samples: 500
        nfev: 1
        model: lag_delay
      neg:
        K: 0.15006990483192428
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.0001383768478074777
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.001996465095327598
        r2: 0.9995344024717261
        n_samples: 500
        nfev: 1
        model: lag_delay
      pos_2:
        K: 0.14771730604490327
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.0001936768343862697
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.0018577634939826318
        r2: 0.9996025238289853
        n_samples: 250
        nfev: 1
        model: lag_delay
      neg_2:
        K: 0.1482630944714325
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.00019377098480191014
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.001984281432570186
        r2: 0.9995498983987255
        n_samples: 250
        nfev: 1
        model: lag_delay
      pos_3:
        K: 0.1479165739216792
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.00019371117385013812
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.00201544863278745
        r2: 0.9995334772831689
        n_samples: 250
        nfev: 1
        model: lag_delay
      neg_3:
        K: 0.148048012658588
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.00019373384644507928
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.001934615131190023
        r2: 0.9995708953106526
        n_samples: 250
        nfev: 1
        model: lag_delay
      pos_4:
        K: 0.14805266216340243
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.00019373464878405552
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.0019430432112203188
        r2: 0.9995671772054544
        n_samples: 250
        nfev: 1
        model: lag_delay
      neg_4:
        K: 0.14832990748779376
        tau: 0.07208288472792407
        theta: 1.0e-10
        K_se: 0.0001937825309861799
        tau_se: 0.005634313551547862
        theta_se: 0.005478480185688321
        rmse: 0.002063387451200648
        r2: 0.999513751187562
        n_samples: 250
        nfev: 1
        model: lag_delay
  controller:
    order: 1
    b0: 0.41400852435048424
    omega_cl: 7.050429332435452
    k_eso: 2.5
    half_gain: true
    input_delay: 0
    deadband_pos: 0.47385016831408955
    deadband_neg: 0.4747607102850204
    deadband_stop_pos: 0.47385016831408955
    deadband_stop_neg: 0.4747607102850204
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings:
  - identified delay 0.000 s (standard error 0.005 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.0944826054352019
    nrmse_worst: 0.10429647272643827
    hfr: 0.008853106249208624
    saturation: 0.0
    nrmse_nominal: 0.09500151096827521
    rule_nrmse: 0.16901349920658088
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.1478601872680301
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.016435440557064963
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
