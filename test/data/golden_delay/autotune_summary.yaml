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
    d_neg: 0.53865
    delay_shift_samples: 29
    d_stop_pos: 0.500081905639017
    d_stop_neg: 0.5010930600997947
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
        d_hat: 0.53865
        rmse: 0.001974392829182384
        n_samples: 1933
    flow_lines:
      neg:
        d_hat: 0.5007061809320186
        d_se: 0.0009236251147038391
        K: 0.14544941330368383
        K_se: 0.0002475057874718367
        n_levels: 2
      pos:
        d_hat: 0.49955140893264943
        d_se: 0.0008946311345344126
        K: 0.14475456512658472
        K_se: 0.0002333753626319621
        n_levels: 2
  plant:
    K: 0.14508158910272886
    tau: 0.12220616359375962
    theta: 0.1686172959557853
    K_se: 0.00016979707109688038
    tau_se: 0.005023728609377181
    theta_se: 0.004690524257398892
    fits:
      pos:
        K: 0.14791811600883917
        tau: 0.11536861871935523
        theta: 0.17687971001933944
        K_se: 0.0003341307256341786
        tau_se: 0.013140787861499963
        theta_se: 0.012217708031869539
        rmse: 0.0019856021029805806
        r2: 0.9994133196867445
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg:
        K: 0.14872874105382444
        tau: 0.13539594851146883
        theta: 0.15830010039600695
        K_se: 0.00033361866837688665
        tau_se: 0.012128910679428393
        theta_se: 0.011079493524483824
        rmse: 0.0018952483706954977
        r2: 0.9994689029703873
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_2:
        K: 0.1478332836888376
        tau: 0.10612827750857015
        theta: 0.1789576966942244
        K_se: 0.00032032380128976405
        tau_se: 0.01315663566362318
        theta_se: 0.012330840088800057
        rmse: 0.0019528078840000019
        r2: 0.9994339733403609
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_2:
        K: 0.1482542109172134
        tau: 0.10856086728849688
        theta: 0.18102609099358963
        K_se: 0.00035043010981293033
        tau_se: 0.014160657561265335
        theta_se: 0.013241671088265178
        rmse: 0.002117772767023468
        r2: 0.9993360148300268
        n_samples: 250
        nfev: 4
        model: lag_delay
      pos_3:
        K: 0.148258748272925
        tau: 0.127216128934028
        theta: 0.16261322493692756
        K_se: 0.0003432055816654876
        tau_se: 0.012904468762230484
        theta_se: 0.01187835185022052
        rmse: 0.001991398489424796
        r2: 0.9994106572952752
        n_samples: 250
        nfev: 4
        model: lag_delay
      neg_3:
        K: 0.14859411012370435
        tau: 0.1341753723642987
        theta: 0.15888512546342726
        K_se: 0.0003775303490804005
        tau_se: 0.01379886741559045
        theta_se: 0.012619253445101673
        rmse: 0.0021516260548933466
        r2: 0.9993138491230329
        n_samples: 250
        nfev: 3
        model: lag_delay
      pos_4:
        K: 0.16419152833515516
        tau: 0.11451157497388419
        theta: 0.17942862066744544
        K_se: 0.0001942038702898153
        tau_se: 0.02042129842085297
        theta_se: 0.020548123137832608
        rmse: 0.001961922387938706
        r2: 0.9995380549120044
        n_samples: 487
        nfev: 3
        model: lag_delay
      neg_4:
        K: 0.16393034858131178
        tau: 0.13611354477167464
        theta: 0.15626273331140964
        K_se: 0.00020105129468144073
        tau_se: 0.01955353656272841
        theta_se: 0.01964331740665122
        rmse: 0.001989470225040068
        r2: 0.9995226947060706
        n_samples: 487
        nfev: 5
        model: lag_delay
  controller:
    order: 1
    b0: 0.2031142247438204
    omega_cl: 4.326748710922226
    k_eso: 3.0
    half_gain: true
    input_delay: 17
    deadband_pos: 0.5940000000000001
    deadband_neg: 0.592515
    deadband_stop_pos: 0.5500900962029187
    deadband_stop_neg: 0.5512023661097742
    g: 0.1
  warnings: []
  search:
    deadband_scale: 1.1
    nrmse: 0.1908449101641483
    nrmse_worst: 0.21285255897417543
    hfr: 0.00848785079095847
    saturation: 0.0
    nrmse_nominal: 0.19545981975811802
    rule_nrmse: 0.3043602546244604
    n_candidates: 2277
    n_checked: 51
    from_rule: false
    reason: ''
    rule:
      order: 1
      b0: 0.14508158910272886
      omega_cl: 2.0
      k_eso: 5.0
      half_gain: true
      input_delay: 17
    uncertainty:
      K_rel: 0.05
      theta: 0.014071572772196676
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
