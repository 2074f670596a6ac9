kneecosim: 1
description: >
  Deep knee bend in the Kansas muscle loading rig (dissertation Ch3): the specimen inverted,
  femur clamped hip end down, tibia free in all six TF and six PF coordinates. The weight of
  the tibial assembly and 89 N on each of the SM and BF tendons flex the knee; the
  quadriceps actuator pays out the tendon by a programmed excursion and its tension is the
  load-cell signal. The experiment's measured excursion is not published: the default
  program is 0.945 x the embedded knee's own quadriceps excursion over 0 -> 120 deg of
  passive flexion (scenarios/passive_flexion.yaml, knee.quadriceps.excursion every 10 deg),
  the factor chosen so that the loaded knee reaches about 120 deg in 8 s as in the
  experiment (unscaled it reached 131 deg). A measured excursion replaces the table (CSV,
  HDF5 or .sto via `file:`). Conditions: --set knee.condition=acl_deficient |
  acl_pcl_deficient (the dissertation's "PCL-resected").
citations:
  - "Ali A. (2017) PhD dissertation, University of Denver, Ch3 (MLR deep knee bend)."
units:
  knee:
    unit: knee
    parameters:
      condition: intact
      prescribe: none
      quadriceps_mode: excursion
      mass_scaling: 10.0
      # the knee's mass-proportional damping would also resist the free flexion, which is
      # the motion itself: with mass scaling 10 it carried half the tibia's weight (peak
      # quadriceps 276 instead of 645 N, measured against an unscaled run)
      undamped: tf.flexion
  rig:
    unit: mlr
tables:
  excursion:
    # quadriceps shortening (+) from the start; lengthening as the knee flexes
    data:
      time: [0.0, 0.6667, 1.3333, 2.0, 2.6667, 3.3333, 4.0, 4.6667, 5.3333, 6.0, 6.6667,
             7.3333, 8.0]
      excursion: [0, -4.85, -12.24, -19.85, -27.25, -34.18, -40.29, -45.58,
                  -50.23, -54.36, -58.12, -61.62, -64.98]
    units: {excursion: mm}
connections:
  - {from: excursion.excursion, to: knee.quadriceps.target_excursion}
  - {from: rig.muscle.SM.force, to: knee.muscle.SM.force}
  - {from: rig.muscle.BF.force, to: knee.muscle.BF.force}
  - {from: rig.ankle.force.x, to: knee.ankle.force.x}
  - {from: rig.ankle.force.y, to: knee.ankle.force.y}
  - {from: rig.ankle.force.z, to: knee.ankle.force.z}
algorithm: {type: jacobi, extrapolation: linear}
step_size: 0.01
stop_time: 8.0
record:
  variables: [knee.tf.flexion, knee.tf.varus, knee.tf.internal, knee.tf.lateral,
              knee.tf.anterior, knee.tf.superior, knee.pf.flexion, knee.pf.rotation,
              knee.pf.tilt, knee.pf.lateral, knee.pf.anterior, knee.pf.superior,
              knee.quadriceps.force, knee.quadriceps.excursion, knee.patellar_tendon.force,
              knee.patellar_tendon.angle, knee.patellar_tendon.moment_arm,
              knee.patellar_force_ratio, knee.contact_force_ratio,
              knee.contact.tf_medial.force, knee.contact.tf_lateral.force, knee.contact.pf.force,
              knee.contact.pf.area, knee.contact.pf.cop_x, knee.contact.pf.cop_y,
              knee.contact.pf.cop_z, knee.ligament.total_tension, knee.ligament.ap_shear,
              knee.energy.kinetic, knee.energy.internal, knee.energy.kinetic_fraction,
              knee.ligament.*.force]
