# The laxity study of kneecosim's diagnosis (README, "Diagnosis"): the shipped laxity
# scenario (passive knee, six tests: +-80 N anterior-posterior, +-8 N.m internal-external,
# +-10 N.m varus-valgus; here 2 s to settle and 1.5 s holds) fitted at 0, 30 and 60 deg and
# held out at 15 and 45 deg, the tibia's pose compared where it is at rest.
# The measured files are those `kneecosim synthesize synth.yaml ... -o data/` writes;
# for a specimen's own data, point `measured` at its files (HDF5, CSV or .sto/.mot).
kneecosim_study: 1
trials:
  - name: fit
    scenario: laxity
    stop_time: 54.0
    channels: [knee.tf.anterior, knee.tf.internal, knee.tf.varus]
    set: {rig.angles: "0,30,60", rig.settle_time: 2.0, rig.hold_time: 1.5}
    measured: data/fit.h5
  - name: holdout
    scenario: laxity
    stop_time: 36.0
    role: holdout
    channels: [knee.tf.anterior, knee.tf.internal, knee.tf.varus]
    set: {rig.angles: "15,45", rig.settle_time: 2.0, rig.hold_time: 1.5}
    measured: data/holdout.h5
candidates: all
