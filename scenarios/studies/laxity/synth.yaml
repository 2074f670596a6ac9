# study.yaml's trials run by the explicit knee (the honest twin: the data do not come from
# the quasi-static solver the diagnosis fits with; 5 /s of numerical damping so that the
# holds end at rest), for `kneecosim synthesize synth.yaml --hidden ... -o data/`.
kneecosim_study: 1
trials:
  - name: fit
    scenario: laxity
    stop_time: 54.0
    channels: [knee.tf.anterior, knee.tf.internal, knee.tf.varus]
    set: {rig.angles: "0,30,60", rig.settle_time: 2.0, rig.hold_time: 1.5,
          knee.solver: explicit, knee.numerical_damping: 5}
    measured: fit.h5
  - name: holdout
    scenario: laxity
    stop_time: 36.0
    role: holdout
    channels: [knee.tf.anterior, knee.tf.internal, knee.tf.varus]
    set: {rig.angles: "15,45", rig.settle_time: 2.0, rig.hold_time: 1.5,
          knee.solver: explicit, knee.numerical_damping: 5}
    measured: holdout.h5
candidates: all
