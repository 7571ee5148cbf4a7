# Unitree G1 (29 DOF) as published, on one foot (left_ankle_roll_link), the other leg
# lifted, a slow motion; written by scripts/make_robot_scenarios.py.
#
# Gains: the thesis's (kp 5, kd 2.5: a bandwidth of 2.2 rad/s), not a real servo's, by
# measurement (`drake-ivc run g1_one_leg --set controller.bandwidth_rad_s=W --set
# controller.damping_ratio=1 --json`, welded and with robot.contact=ground): at 42°, W
# 10/20/30 rad/s: nominal's ZMP 5.1 mm off at each (the computed torque's feedforward
# tracks at any gains); invariance welded fell (link_below_ground at 3.31/2.63/2.53 s,
# 90% corrective steps), on the ground fell (foot_tipped 3.86 s, foot_tipped 2.48 s,
# foot_unloaded 1.41 s). At these gains invariance control holds (below). A search for
# another motion at 20 rad/s (make_robot_scenarios.py --bandwidth-rad-s 20) has not been
# run yet.
#
# Posture: `drake-ivc pose` with --fix right_knee_joint=60 --fix
# right_hip_pitch_joint=-40 (CoM 1.0 mm from the sole's centroid, lowest moving link 52
# mm up).
#
# Motion: left_shoulder_roll_joint, right_shoulder_roll_joint in phase at 0.5 Hz; the
# amplitude is the smallest whole degree with nominal control's ZMP at least 5 mm off
# the sole, welded (doubling from 2°, then bisection). Tried: 2° -> -25.1 mm, 4° ->
# -23.4 mm, 8° -> -20.1 mm, 16° -> -13.8 mm, 32° -> -1.3 mm, 64° -> +18.1 mm, 48° ->
# +8.2 mm, 40° -> +4.0 mm, 44° -> +6.2 mm, 42° -> +5.1 mm, 41° -> +4.6 mm.
#
# At margin 3 mm invariance control did not hold: welded fell (foot_unloaded), ground
# fell (foot_tipped, tilt 4.99°).
#
# Checked (margin 0 mm): invariance control welded: balanced, ZMP left the sole: False;
# on the ground: balanced, max tilt 0.109° (asked < 0.5°), CoP within 0.1 mm of the ZMP.
name: g1_one_leg
robot:
  name: g1
  model_file: package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
  stance_foot_body: left_ankle_roll_link
  sole_polygon: []                 # from the foot's collision geometry
  fall_rule: link_below_ground
  torque_limits: model             # the URDF's <limit effort>
zmp:
  method: wrench                   # the links' real inertias
controller:
  margin_m: 0                  # kept inside every edge, m
reference:                         # q_des,i = A_i sin(2π f_i t) + c_i
  amplitude_deg: {left_shoulder_roll_joint: 42, right_shoulder_roll_joint: 42}
  frequency_hz: {left_shoulder_roll_joint: 0.5, right_shoulder_roll_joint: 0.5}
  offset_deg: &posture {left_hip_pitch_joint: 0.153701, left_hip_roll_joint: 1.67572, left_hip_yaw_joint: -0.530574, left_knee_joint: 0.314887, left_ankle_pitch_joint: 0.481979, left_ankle_roll_joint: 9.29952, right_hip_pitch_joint: -40, right_hip_roll_joint: 0.619754, right_hip_yaw_joint: -0.285888, right_knee_joint: 60, right_ankle_pitch_joint: -0.000255, right_ankle_roll_joint: 0.003939, waist_yaw_joint: 0.168524, waist_roll_joint: -0.893927, waist_pitch_joint: -0.072454, left_shoulder_pitch_joint: 0.01301, left_shoulder_roll_joint: 0.176474, left_shoulder_yaw_joint: 0.087263, left_elbow_joint: -0.015533, left_wrist_pitch_joint: -0.00335, left_wrist_yaw_joint: 0.007081, right_shoulder_pitch_joint: -0.035166, right_shoulder_roll_joint: 0.173229, right_shoulder_yaw_joint: 0.087218, right_elbow_joint: -0.015552, right_wrist_roll_joint: 8.9e-05, right_wrist_pitch_joint: -0.003353, right_wrist_yaw_joint: 0.007079}
start_on_reference: true
initial_q_deg: *posture
duration_s: 4.0
