# G1's one-leg dance with one 6 N·s push forward at 1 s, at the chest.
#
# G1's one-leg dance (g1_one_leg_dance.yaml: posture and amplitudes) with one
# 6 N·s push forward at 1 s, at the chest (0.2 m above torso_link's origin at
# the waist). The LIP bound along +x is 9.98 N·s. Measured: nominal control
# falls (foot unloaded at 1.88 s); invariance control stays balanced although
# the model's torque limits cut its command on 394 steps (and joints pass
# their position limits on 995 steps, counted: the plant ignores them); qp,
# which sees the torque limits, is never cut. At 8 N·s both fall, with the
# limits or without (the report's "A real humanoid" has the table).
#
# Gains: the thesis's (kp 5, kd 2.5: a bandwidth of 2.2 rad/s), not a real servo's, by
# measurement (`drake-ivc run g1_push_forward --set controller.bandwidth_rad_s=W --set
# controller.damping_ratio=1 --json`, welded and with robot.contact=ground): at W
# 10/20/30 rad/s invariance control welded would_tip at the push (1.01/1.01/1.00 s, the
# ZMP 0.3 mm off the sole, the model's torque limits cutting the command on 295/367/488
# steps); on the ground it fell (foot_unloaded 1.08 s, foot_unloaded 1.01 s, foot_tipped
# 0.85 s, before the push); nominal control fell welded at each (foot_unloaded 1.01-1.02
# s).
name: g1_push_forward
robot:
  name: g1
  model_file: package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
  stance_foot_body: left_ankle_roll_link
  sole_polygon: []                 # from the foot's four collision spheres
  fall_rule: link_below_ground
  torque_limits: model             # the URDF's <limit effort>
zmp:
  method: wrench                   # G1's links have real inertias
reference:                         # q_des,i = A_i sin(2π f_i t) + c_i, by joint name
  amplitude_deg: {left_shoulder_pitch_joint: 20, right_shoulder_pitch_joint: 20,
                  waist_yaw_joint: 20, waist_roll_joint: 2}
  frequency_hz: {left_shoulder_pitch_joint: 1, right_shoulder_pitch_joint: 1,
                 waist_yaw_joint: 0.5, waist_roll_joint: 1}
  offset_deg: &posture {left_hip_pitch_joint: 0.15363, left_hip_roll_joint: 1.675591,
    left_hip_yaw_joint: -0.53061, left_knee_joint: 0.314634, left_ankle_pitch_joint: 0.481542,
    left_ankle_roll_joint: 9.298976, right_hip_pitch_joint: -40.0, right_hip_roll_joint: 0.619719,
    right_hip_yaw_joint: -0.285872, right_knee_joint: 60.0, right_ankle_pitch_joint: -0.000255,
    right_ankle_roll_joint: 0.003939, waist_yaw_joint: 0.168515, waist_roll_joint: -0.893878,
    waist_pitch_joint: -0.072406, left_shoulder_pitch_joint: 0.013002,
    left_shoulder_roll_joint: 0.176464, left_shoulder_yaw_joint: 0.087258,
    left_elbow_joint: -0.015532, left_wrist_pitch_joint: -0.00335, left_wrist_yaw_joint: 0.00708,
    right_shoulder_pitch_joint: -0.035172, right_shoulder_roll_joint: 0.173219,
    right_shoulder_yaw_joint: 0.087213, right_elbow_joint: -0.015551,
    right_wrist_roll_joint: 8.9e-05, right_wrist_pitch_joint: -0.003353,
    right_wrist_yaw_joint: 0.007079}
controller:
  mode: invariance
  solution: weighted               # weights 1: the plain pseudo-inverse
  kp: 5.0                          # the thesis's gains: see the header
  kd: 2.5
  period_s: 0.001
start_on_reference: true
initial_q_deg: *posture
duration_s: 5.0
pushes:
  - {time_s: 1.0, impulse_Ns: [6.0, 0.0, 0.0], duration_s: 0.01, body: torso_link, p_BoBq_B: [0.0, 0.0, 0.2]}
limit:
  # Rest within 6 s, not 3: the thesis's soft gains (kp 5, kd 2.5: decay
  # 1.25/s), which no controller brings to rest within 3 s even unpushed.
  horizon_s: 6.0
