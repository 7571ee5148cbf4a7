# iCub (reduced) as published, on one foot (l_sole), the other leg lifted, a slow
# motion; written by scripts/make_robot_scenarios.py.
#
# Gains: the thesis's (kp 5, kd 2.5: a bandwidth of 2.2 rad/s), not a real servo's, by
# measurement (`drake-ivc run icub_one_leg --set controller.bandwidth_rad_s=W --set
# controller.damping_ratio=1 --json`, welded and with robot.contact=ground): at 35°, W
# 10/20/30 rad/s: nominal's ZMP 5.5 mm off at each; invariance welded fell
# (link_below_ground at 2.56/2.34/2.35 s), on the ground fell (foot_tipped 1.87 s,
# foot_unloaded 1.28 s, 1.29 s). At these gains invariance control holds (below). A
# search for another motion at 20 rad/s (make_robot_scenarios.py --bandwidth-rad-s 20)
# has not been run yet.
#
# Posture: `drake-ivc pose` with --fix r_knee=-60 --fix r_hip_pitch=40 (CoM 1.0 mm from
# the sole's centroid, lowest moving link 36 mm up).
#
# Motion: torso_roll in phase at 0.5 Hz; the amplitude is the smallest whole degree with
# nominal control's ZMP at least 5 mm off the sole, welded (doubling from 2°, then
# bisection). Tried: 2° -> -27.4 mm, 4° -> -25.3 mm, 8° -> -21.1 mm, 16° -> -12.7 mm,
# 32° -> +2.9 mm, 38° -> +8.1 mm, 35° -> +5.6 mm, 33° -> +3.8 mm, 34° -> +4.7 mm.
#
# Checked (margin 3 mm): invariance control welded: balanced, ZMP left the sole: False;
# on the ground: balanced, max tilt 0.127° (asked < 0.5°), CoP within 0.4 mm of the ZMP.
name: icub_one_leg
robot:
  name: icub
  model_file: package://example-robot-data/robots/icub_description/robots/icub_reduced.urdf
  stance_foot_body: l_sole
  sole_polygon: []                 # from the foot's collision geometry
  fall_rule: link_below_ground
  torque_limits: model             # the URDF's <limit effort>
zmp:
  method: wrench                   # the links' real inertias
controller:
  margin_m: 0.003                  # kept inside every edge, m
reference:                         # q_des,i = A_i sin(2π f_i t) + c_i
  amplitude_deg: {torso_roll: 35}
  frequency_hz: {torso_roll: 0.5}
  offset_deg: &posture {torso_yaw: -0.031555, l_ankle_pitch: -0.545126, l_ankle_roll: 8.23958, l_elbow: 5.5, l_wrist_prosup: 0.000416, l_wrist_yaw: -0.00114, l_hip_pitch: 0.028963, l_hip_roll: 1.34651, l_knee: 0.28042, l_shoulder_pitch: 0.03305, l_shoulder_roll: 0.196036, l_shoulder_yaw: -0.013212, l_hip_yaw: -0.489039, l_wrist_pitch: -0.009271, r_ankle_pitch: -0.003726, r_ankle_roll: -0.012529, r_elbow: 5.5, r_wrist_prosup: -0.000578, r_wrist_yaw: -0.001148, r_hip_pitch: 40, r_hip_roll: -0.810137, r_knee: -60, r_shoulder_pitch: -0.069462, r_shoulder_yaw: 0.013043, r_hip_yaw: 0.262305, r_wrist_pitch: 0.009583, torso_pitch: 0.050075, torso_roll: 0.52312}
start_on_reference: true
initial_q_deg: *posture
duration_s: 4.0
