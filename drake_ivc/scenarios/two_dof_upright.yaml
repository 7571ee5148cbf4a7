# Thesis section 4.1.2: hold the pendulum upright (q_des = 0) from rest at
# q(0) = (a, a); a small a recovers, a slightly larger a falls although the
# ZMP never leaves the sole.
name: two_dof_upright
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
  amplitude_deg: [0.0, 0.0]
  frequency_hz: [1.0, 1.0]
  offset_deg: [0.0, 0.0]
controller:
  mode: invariance
  solution: weighted
  weights: [1.0, 1.0]         # W = I (section 4.1.2)
  kp: 5.0
  kd: 2.5
  period_s: 0.001
initial_q_deg: [8.0, 8.0]
duration_s: 5.0
limit:
  # The limit of balance's rest criterion over 6 s, not the default 3 s: the
  # thesis's soft gains (kp 5, kd 2.5: decay 1.25/s) take about 4 s to bring
  # a 20° start within 0.5°, so over 3 s no controller "recovers" what it
  # plainly holds.
  horizon_s: 6.0
