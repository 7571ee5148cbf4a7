# PAL Talos (full v2) as published, on one foot (left_sole_link), the other leg lifted,
# a slow motion; written by scripts/make_robot_scenarios.py.
#
# Gains: a real servo's, bandwidth 20 rad/s, damping ratio 1 (kp 400, kd 40). Chosen by
# measurement: at 19°, W 10/20/30 rad/s: nominal's ZMP 7.1/7.0/7.0 mm off; invariance
# welded balanced at each (corrective steps 21/24/26%), on the ground balanced, tilt
# 0.036/0.037/0.038°, final tracking error 0.09/0.05/0.03°. The amplitude search and the
# check below ran at the thesis's gains (kp 5, kd 2.5); nominal control's ZMP does not
# depend on the gains (its computed torque's feedforward tracks the reference exactly:
# 7.0 mm off at 19° at 20 rad/s), and at 20 rad/s invariance control holds: welded
# balanced, on the ground balanced, tilt 0.037°, final tracking error 0.05°.
#
# Posture: `drake-ivc pose` with --fix leg_right_4_joint=60 --fix leg_right_3_joint=-40
# (CoM 1.0 mm from the sole's centroid, lowest moving link 141 mm up).
#
# Motion: leg_right_2_joint in phase at 1.5 Hz; the amplitude is the smallest whole
# degree with nominal control's ZMP at least 5 mm off the sole, welded (doubling from
# 2°, then bisection). Tried: 2° -> -51.1 mm, 4° -> -44.9 mm, 8° -> -31.9 mm, 16° ->
# -3.9 mm, 29° -> +43.8 mm, 22° -> +18.1 mm, 19° -> +7.1 mm, 17° -> -0.2 mm, 18° -> +3.4
# mm.
#
# Not enough: leg_right_2_joint at 0.5 Hz reached -26.3 mm (at 29°, the limits).
#
# Not enough: leg_right_2_joint at 1 Hz reached -0.7 mm (at 29°, the limits).
#
# Checked (margin 3 mm): invariance control welded: balanced, ZMP left the sole: False;
# on the ground: balanced, max tilt 0.035° (asked < 0.5°), CoP within 0.0 mm of the ZMP.
#
# Note: the grippers' mimic joints locked (robot.locked_joints).
name: talos_one_leg
robot:
  name: talos
  model_file: package://example-robot-data/robots/talos_data/robots/talos_full_v2.urdf
  stance_foot_body: left_sole_link
  sole_polygon: []                 # from the foot's collision geometry
  fall_rule: link_below_ground
  torque_limits: model             # the URDF's <limit effort>
zmp:
  method: wrench                   # the links' real inertias
controller:
  margin_m: 0.003                  # kept inside every edge, m
  bandwidth_rad_s: 20              # a servo's: kp = ω² = 400, kd = 2ζω = 40
  damping_ratio: 1
reference:                         # q_des,i = A_i sin(2π f_i t) + c_i
  amplitude_deg: {leg_right_2_joint: 19}
  frequency_hz: {leg_right_2_joint: 1.5}
  offset_deg: &posture {torso_1_joint: -0.033536, torso_2_joint: -0.048736, head_1_joint: -0.003149, head_2_joint: 0.001087, arm_left_1_joint: 0.030168, arm_left_2_joint: 0.500001, arm_left_3_joint: 0.003553, arm_left_4_joint: 0.014599, arm_left_5_joint: 0.000627, arm_left_6_joint: 0.011071, arm_left_7_joint: 0.002093, arm_right_1_joint: -0.01334, arm_right_2_joint: -0.500001, arm_right_3_joint: 0.002364, arm_right_4_joint: 0.014823, arm_right_5_joint: -0.000327, arm_right_6_joint: 0.010904, arm_right_7_joint: 0.002172, gripper_right_joint: -8.8e-05, leg_left_1_joint: -0.008669, leg_left_2_joint: 1.34536, leg_left_3_joint: 0.264469, leg_left_4_joint: 0.693587, leg_left_5_joint: 1.08695, leg_left_6_joint: 5.53078, leg_right_1_joint: 0.125179, leg_right_2_joint: 0.278913, leg_right_3_joint: -40, leg_right_4_joint: 60, leg_right_5_joint: 0.000893, leg_right_6_joint: 0.00666}
start_on_reference: true
initial_q_deg: *posture
duration_s: 4.0
