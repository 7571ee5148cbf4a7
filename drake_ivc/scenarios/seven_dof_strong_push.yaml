# Thesis section 4.2: the dance with one 3.0 N·s push along x at 1 s (the collapse).
name: seven_dof_strong_push
robot:
  name: seven_dof
  model_file: package://drake_ivc/seven_dof_humanoid.sdf
  stance_foot_body: foot
  # The thesis's sole, table A.1 (foot frame, m; the model has no collision
  # geometry to take it from).
  sole_polygon: [[-0.050, 0.012], [-0.025, 0.035], [0.000, 0.045], [0.050, 0.050],
                 [0.100, 0.050], [0.150, 0.040], [0.175, 0.028], [0.197, 0.000],
                 [0.175, -0.028], [0.150, -0.040], [0.100, -0.050], [0.050, -0.050],
                 [0.000, -0.045], [-0.025, -0.035], [-0.050, -0.012]]
  fall_rule: link_below_ground
reference:                         # table A.4: q_des,i = A_i sin(2π f t) + c_i
  amplitude_deg: [2.5, 10, -10, 0, -10, 20, -20]
  frequency_hz: [1, 1, 1, 1, 1, 1, 1]
  offset_deg: [5, 20, -20, 0, 20, -90, -90]
controller:
  mode: invariance
  solution: weighted
  weights: [5, 1, 1, 5, 15, 10, 10]  # section 4.2
  kp: 5.0
  kd: 2.5
  period_s: 0.001
start_on_reference: true           # q(0) = q_des(0), q̇(0) = q̇_des(0)
initial_q_deg: [5, 20, -20, 0, 20, -90, -90]
duration_s: 5.0
pushes:                            # at the middle of the torso (sdf/README.md)
  - {time_s: 1.0, impulse_Ns: [3.0, 0.0, 0.0], duration_s: 0.01, body: torso, p_BoBq_B: [0.0, 0.0, 0.15]}
limit:
  # Rest within 6 s, not 3: the thesis's soft gains (kp 5, kd 2.5: decay
  # 1.25/s) take about 4 s to settle a start of 20° within 0.5°.
  horizon_s: 6.0
  # The model has no joint limits: the LIP-plus-flywheel bound assumes each
  # hip (and knee) turns the upper body at most 45° (torque unlimited, as
  # in the model). An assumption, not a number of the thesis.
  flywheel_theta_max_deg: 45.0
