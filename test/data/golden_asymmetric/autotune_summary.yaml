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
    d_pos: 0.44977662109360217
    d_neg: 0.3493977190476652
    delay_shift_samples: 0
    lag_samples: 9.924135417763644
    d_stop_pos: 0.44977662109360217
    d_stop_neg: 0.3493977190476652
    fits:
      start_pos:
        d_hat: 0.45445
        d_se: 0.0036352708805881557
        rmse: 0.0020047714637557983
        n_samples: 1884
      stop_pos:
        d_hat: 0.44845
        d_se: 0.003597004871318811
        rmse: 0.002007507833066314
        n_samples: 592
      start_neg:
        d_hat: 0.3452499999999999
        d_se: 0.0039796649640122875
        rmse: 0.002016317281822094
        n_samples: 1859
      stop_neg:
        d_hat: 0.3504999999999998
        d_se: 0.0032526107878946505
        rmse: 0.0019433192296273718
        n_samples: 652
    se:
      start_pos: 0.0006035786833026886
      start_neg: 0.000680542173938234
      stop_pos: 0.0006035786833026886
      stop_neg: 0.000680542173938234
    flow_lines:
      neg:
        d_hat: 0.34952266313775854
        d_se: 0.00069071630085781
        K: 0.1996787173558792
        K_se: 0.00020621827344792474
        n_levels: 2
      pos:
        d_hat: 0.4496441364106252
        d_se: 0.0006120742598551327
        K: 0.19983169691835992
        K_se: 0.00020853992464237725
        n_levels: 2
  plant:
    K: 0.19975435084529095
    tau: 0.09924135417763644
    theta: 1.1894263071047508e-13
    K_se: 0.00014663227533776352
    tau_se: 0.004110755127062065
    theta_se: 0.0038082789873137303
    lag_sum_se: 0.0011449156665849635
    split_resolved: true
    fits:
      pos:
        K: 0.20310274931897657
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.0002129667416833861
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.0019386428580299643
        r2: 0.99959177293495
        n_samples: 381
        nfev: 2
        model: lag_delay
      neg:
        K: 0.1984020199500673
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.00020726739707577433
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.002150446767686178
        r2: 0.9994919525735628
        n_samples: 388
        nfev: 2
        model: lag_delay
      pos_2:
        K: 0.2007311492988725
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.0002947683725470281
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.002148595542535197
        r2: 0.9995259373231954
        n_samples: 197
        nfev: 2
        model: lag_delay
      neg_2:
        K: 0.19983577114185364
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.0002923853153516992
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.0019324406112997343
        r2: 0.9996170218217905
        n_samples: 198
        nfev: 2
        model: lag_delay
      pos_3:
        K: 0.19995704287733912
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.0002924210640382347
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.0019849366407717127
        r2: 0.9995964297734725
        n_samples: 198
        nfev: 2
        model: lag_delay
      neg_3:
        K: 0.19949388641024735
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.00029228462725795155
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.0018857288030809762
        r2: 0.9996340558015704
        n_samples: 198
        nfev: 2
        model: lag_delay
      pos_4:
        K: 0.20045020649366233
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.00029682886702519476
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.0020940690944597773
        r2: 0.9995437049013175
        n_samples: 196
        nfev: 2
        model: lag_delay
      neg_4:
        K: 0.1990743970128013
        tau: 0.09924135417763644
        theta: 1.1894263071047508e-13
        K_se: 0.00029007179529208
        tau_se: 0.004110755127062065
        theta_se: 0.0038082789873137303
        rmse: 0.002012014818323597
        r2: 0.999585939020529
        n_samples: 199
        nfev: 2
        model: lag_delay
  controller:
    order: 1
    b0: 0.9501971811118792
    omega_cl: 7.965793368643143
    k_eso: 3.0
    half_gain: true
    input_delay: 0
    deadband_pos: 0.5284875297849825
    deadband_neg: 0.41054231988100653
    deadband_stop_pos: 0.5284875297849825
    deadband_stop_neg: 0.41054231988100653
    g: 0.1
    gain_scale_pos: 1.0
    gain_scale_neg: 1.0
  warnings:
  - identified delay 0.000 s (standard error 0.004 s) is not significant; tuned as
    0
  search:
    deadband_scale: 1.1749999999999998
    nrmse: 0.13691486807327033
    nrmse_worst: 0.14950800522892893
    hfr: 0.008611008608299546
    saturation: 0.0
    nrmse_nominal: 0.13838689710541396
    rule_nrmse: .nan
    n_candidates: 1277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.19975435084529095
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 0
    uncertainty:
      K_rel: 0.05
      theta: 0.01142483696194119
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
