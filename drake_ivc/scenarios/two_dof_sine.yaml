# Thesis section 4.1.1: the 2-DOF pendulum tracking a sine from rest at q = 0,
# the ZMP kept on the sole by invariance control (weighted option, W = I).
name: two_dof_sine
robot:
  name: two_dof
  model_file: package://drake_ivc/two_dof_pendulum.sdf
  stance_foot_body: foot
  # The thesis's sole, table A.1 (foot frame, m; the model has no collision
  # geometry to take it from).
  sole_polygon: [[-0.050, 0.012], [-0.025, 0.035], [0.000, 0.045], [0.050, 0.050],
                 [0.100, 0.050], [0.150, 0.040], [0.175, 0.028], [0.197, 0.000],
                 [0.175, -0.028], [0.150, -0.040], [0.100, -0.050], [0.050, -0.050],
                 [0.000, -0.045], [-0.025, -0.035], [-0.050, -0.012]]
  fall_rule: joint_beyond_90deg
reference:
  amplitude_deg: [0.5, 2.5]   # section 4.1.1
  frequency_hz: [2.0, 1.0]
  offset_deg: [0.0, 0.0]
controller:
  mode: invariance
  solution: weighted
  weights: [1.0, 1.0]         # W = I; the thesis varies w22 against w11
  kp: 5.0                     # table 4.1
  kd: 2.5
  period_s: 0.001
initial_q_deg: [0.0, 0.0]
duration_s: 5.0
