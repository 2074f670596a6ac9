kneecosim: 1
description: >
  Passive flexion of the embedded natural knee: femur fixed, tibia flexed 0 -> 120 deg in
  8 s by a prescribed TF flexion; the other five TF and all six PF coordinates free under a
  20 N quadriceps tone (split among the heads by Farahmand et al. 1998). Solved
  quasi-statically (Smith et al. 2016): each 50 ms step, 0.75 deg of flexion, is the
  knee's static equilibrium. --set knee.solver=explicit integrates it instead, mass
  scaling 10 and numerical damping keeping the kinetic energy a small fraction of the
  internal energy (add knee.numerical_damping=5: at the default 20 /s the tibia's
  internal rotation lags ~1 deg behind its equilibrium near 30 deg). Reads like the dissertation's passive flexion checks before loading
  (Ch3, Ch4): screw-home rotation, patellar flexion, PF contact travel, tendon angle.
citations:
  - Ali2017          # Ch3-Ch4
  - Farahmand1998    # the split of the quadriceps force among its heads
  - Smith2016        # quasi-static solution of the knee (COMAK)
units:
  knee:
    unit: knee
    parameters:
      prescribe: tf.flexion
      solver: quasi_static
      mass_scaling: 10.0             # for --set knee.solver=explicit
      quadriceps.applied_force: 20.0
tables:
  flexion:
    data: {time: [0.0, 8.0], angle: [0.0, 120.0]}
    units: {angle: deg}
connections:
  - {from: flexion.angle, to: knee.prescribed.tf.flexion}
algorithm: {type: jacobi, extrapolation: linear}
step_size: 0.05      # quasi-static: one equilibrium per step (explicit: any step)
stop_time: 8.0
record:
  variables: [knee.tf.flexion, knee.tf.varus, knee.tf.internal, knee.tf.lateral,
              knee.tf.anterior, knee.tf.superior, knee.pf.flexion, knee.pf.rotation,
              knee.pf.tilt, knee.pf.lateral, knee.pf.anterior, knee.pf.superior,
              knee.quadriceps.force, knee.patellar_tendon.force, knee.patellar_tendon.angle,
              knee.patellar_tendon.moment_arm, knee.contact.tf_medial.force,
              knee.contact.tf_lateral.force, knee.contact.pf.force, knee.contact.pf.area,
              knee.contact.pf.cop_y, knee.ligament.total_tension, knee.energy.kinetic,
              knee.energy.internal, knee.energy.kinetic_fraction]
