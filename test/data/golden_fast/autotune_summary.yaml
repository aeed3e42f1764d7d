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
    d_pos: 0.3868807930562148
    d_neg: 0.3863327810266219
    delay_shift_samples: 7
    d_stop_pos: 0.3868807930562148
    d_stop_neg: 0.3863327810266219
    fits:
      start_pos:
        d_hat: 0.38639999999999997
        rmse: 0.0019170164012009285
        n_samples: 1160
      stop_pos:
        d_hat: 0.39974999999999994
        rmse: 0.002103067515602555
        n_samples: 528
      start_neg:
        d_hat: 0.38760000000000006
        rmse: 0.0019820759405493856
        n_samples: 1162
      stop_neg:
        d_hat: 0.39824999999999994
        rmse: 0.0019730786932621795
        n_samples: 545
    flow_lines:
      neg:
        d_hat: 0.3862752643055875
        d_se: 0.0007030483061208145
        K: 0.14768343274868465
        K_se: 0.00016716332232944228
        n_levels: 2
      pos:
        d_hat: 0.3869048598341757
        d_se: 0.0007383186214320208
        K: 0.1477419373258827
        K_se: 0.00017444848702346218
        n_levels: 2
  plant:
    K: 0.14771143794418787
    tau: 0.07159890336911653
    theta: 0.0
    K_se: 0.00012069564196849533
    tau_se: 0.0013298058320444213
    theta_se: .nan
    fits:
      pos:
        K: 0.14816427780335323
        tau: 0.07582056928034274
        theta: 0.0
        K_se: 0.0002596813964713693
        tau_se: 0.003680176195959661
        theta_se: .nan
        rmse: 0.0020541258368981445
        r2: 0.9994169372889201
        n_samples: 250
        nfev: 4
        model: lag
      neg:
        K: 0.14762425213473968
        tau: 0.07125756036973642
        theta: 0.0
        K_se: 0.000241595439198807
        tau_se: 0.003441423815440311
        theta_se: .nan
        rmse: 0.0019280099805409638
        r2: 0.9994830373975372
        n_samples: 250
        nfev: 3
        model: lag
      pos_2:
        K: 0.14761099802991756
        tau: 0.07396129217356597
        theta: 0.0
        K_se: 0.0002333004664740979
        tau_se: 0.003320686405230292
        theta_se: .nan
        rmse: 0.001852117232632377
        r2: 0.9995236373113358
        n_samples: 250
        nfev: 4
        model: lag
      neg_2:
        K: 0.14788810964553334
        tau: 0.06958649597436065
        theta: 0.0
        K_se: 0.00023974837811170413
        tau_se: 0.003410838555051895
        theta_se: .nan
        rmse: 0.0019194267773104342
        r2: 0.9994902579207124
        n_samples: 250
        nfev: 4
        model: lag
      pos_3:
        K: 0.14760173984841896
        tau: 0.06760818226142243
        theta: 0.0
        K_se: 0.00025007804996582476
        tau_se: 0.0035669427452404306
        theta_se: .nan
        rmse: 0.0020097274754303208
        r2: 0.9994393557810802
        n_samples: 250
        nfev: 4
        model: lag
      neg_3:
        K: 0.14795222397315774
        tau: 0.07288186468028009
        theta: 0.0
        K_se: 0.0002297343835011196
        tau_se: 0.003263516892643201
        theta_se: .nan
        rmse: 0.001827619153179237
        r2: 0.9995376130015704
        n_samples: 250
        nfev: 4
        model: lag
      pos_4:
        K: 0.1479389868348493
        tau: 0.06505332778968398
        theta: 0.0
        K_se: 0.00017022614569623212
        tau_se: 0.0060888479950008696
        theta_se: .nan
        rmse: 0.0020698270448022585
        r2: 0.9994122060676941
        n_samples: 500
        nfev: 4
        model: lag
      neg_4:
        K: 0.14854059826318403
        tau: 0.07306487817547598
        theta: 0.0
        K_se: 0.0001594012184851499
        tau_se: 0.0056693442751689265
        theta_se: .nan
        rmse: 0.001924068299071782
        r2: 0.9994952555671618
        n_samples: 500
        nfev: 4
        model: lag
  controller:
    order: 1
    b0: 0.49184658031743106
    omega_cl: 7.965793368643143
    k_eso: 2.5
    half_gain: true
    input_delay: 0
    deadband_pos: 0.4739289714938631
    deadband_neg: 0.4732576567576118
    deadband_stop_pos: 0.4739289714938631
    deadband_stop_neg: 0.4732576567576118
    g: 0.1
  warnings:
  - 'step in direction +1 (repeat 4) and 1 more: delay and lag not separable (delay
    fit theta 0.020 s, tau 0.0444 s); used the lag-only fit for every step, tau 0.072
    s'
  search:
    deadband_scale: 1.2249999999999999
    nrmse: 0.09173047838135752
    nrmse_worst: 0.10132468093312369
    hfr: 0.008967577630544992
    saturation: 0.0
    nrmse_nominal: 0.09224522909873863
    rule_nrmse: 0.16890946634657356
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14771143794418787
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
