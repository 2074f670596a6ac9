kneecosim: 1
description: >
  The Grand Challenge subject DM's instrumented total knee replacement (Fregly et al. 2012)
  imported from its OpenSim-JAM model, all six TF coordinates prescribed from the measured
  fluoroscopic gait kinematics, PF free. The kinematics file's column labels do not match
  its values: orchestrator.importers.grand_challenge.grand_challenge_gait_mapping records the
  mapping worked out from DM.osim's joint and implant frames (flexion = -knee_rot_r, from 5
  deg at heel strike to 53 deg in swing), and the table importer turns each row into the
  Grood & Suntay coordinates of DM's body frames. The cycle's duration is not in the file:
  1.2 s (≈, a typical stride; set cycle_duration). The quadriceps force is a stand-in (≈ a
  100 N tone, 400 N in loading response) until the static-optimization unit supplies it.
  Read the PF outputs: with all six TF coordinates imposed, the TF contact force answers the
  sub-millimetre errors of the measured poses against the insert's stiffness (0-10 kN here),
  not the joint's loading. Needs ../shared/data/grand_challenge_dm beside the repository
  (not shipped with the project).
citations:
  - Fregly2012
  - Lenhart2015      # OpenSim-JAM
units:
  knee:
    unit: knee
    structure: {model: {opensim_jam: ../../shared/data/grand_challenge_dm/DM.osim}}
    parameters:
      prescribe: tf
      mass_scaling: 10.0
tables:
  gait:
    importer: grand_challenge_gait
    file: ../../shared/data/grand_challenge_dm/Fluoroscopic_Gait_Data.sto
    model: ../../shared/data/grand_challenge_dm/DM.osim
    cycle_duration: 1.2
  quadriceps:
    data:
      time: [0.0, 0.06, 0.18, 0.3, 0.42, 1.2]
      force: [100.0, 250.0, 400.0, 250.0, 100.0, 100.0]
    units: {force: N}
connections:
  - {from: gait.tf.flexion, to: knee.prescribed.tf.flexion}
  - {from: gait.tf.varus, to: knee.prescribed.tf.varus}
  - {from: gait.tf.internal, to: knee.prescribed.tf.internal}
  - {from: gait.tf.lateral, to: knee.prescribed.tf.lateral}
  - {from: gait.tf.anterior, to: knee.prescribed.tf.anterior}
  - {from: gait.tf.superior, to: knee.prescribed.tf.superior}
  - {from: quadriceps.force, to: knee.quadriceps.applied_force}
algorithm: {type: jacobi, extrapolation: linear}
step_size: 0.01
stop_time: 1.2
record:
  variables: [knee.tf.*, knee.pf.*, knee.quadriceps.force, knee.patellar_tendon.*,
              knee.patellar_force_ratio, knee.contact_force_ratio, knee.contact.*,
              knee.ligament.total_tension, knee.energy.kinetic_fraction]
