# human_description (y-up) as published, on one foot (left_foot), the other leg lifted,
# a slow motion; written by scripts/make_robot_scenarios.py.
#
# Gains: a real servo's, bandwidth 20 rad/s, damping ratio 1 (kp 400, kd 40). Chosen by
# measurement: at 27°, W 10/20/30 rad/s: nominal's ZMP 9.0 mm off at each; invariance
# welded balanced at each (corrective steps 21/24/25%), on the ground balanced,
# balanced, fell (foot_unloaded 1.92 s); tilt 0.037/0.037/0.82°, final tracking error
# 0.10/0.04/0.94°. The amplitude search and the check below ran at the thesis's gains
# (kp 5, kd 2.5); nominal control's ZMP does not depend on the gains (its computed
# torque's feedforward tracks the reference exactly: 9.0 mm off at 27° at 20 rad/s), and
# at 20 rad/s invariance control holds: welded balanced, on the ground balanced, tilt
# 0.037°, final tracking error 0.04°.
#
# Posture: `drake-ivc pose` with --fix right_knee_Z=60 --fix right_hip_Z=40 --fix
# middle_lumbar_Z=30 (CoM 1.0 mm from the sole's centroid, lowest moving link 175 mm
# up).
#
# Motion: middle_lumbar_Z in phase at 0.5 Hz; the amplitude is the smallest whole degree
# with nominal control's ZMP at least 5 mm off the sole, welded (doubling from 2°, then
# bisection). Tried: 2° -> -57.5 mm, 4° -> -57.1 mm, 8° -> -55.7 mm, 16° -> -48.3 mm,
# 32° -> +34.5 mm, 24° -> -6.3 mm, 28° -> +14.4 mm, 26° -> +4.1 mm, 27° -> +9.2 mm.
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40}, middle_lumbar_X at 0.5 Hz:
# +340571 mm at 7° (not moderate: the effort limit of left_ankle_X at 0.261 s cut the
# command; at 6° -30.8 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40}, middle_lumbar_X at 1 Hz: +122
# mm at 3° (not moderate: the effort limit of left_ankle_X at 0.105 s cut the command;
# at 2° -30.6 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40}, right_hip_X at 0.5 Hz: +1914
# mm at 33° (not moderate: the effort limit of left_ankle_X at 0.158 s cut the command;
# at 32° -2.5 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40}, right_hip_X at 1 Hz: +479 mm
# at 14° (not moderate: the effort limit of left_ankle_X at 0.118 s cut the command; at
# 13° -26.3 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40}, middle_lumbar_Z at 0.5 Hz:
# +537367 mm at 25° (not moderate: the effort limit of left_ankle_Z at 0.372 s cut the
# command; at 24° -9.9 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40}, middle_lumbar_Z at 1 Hz:
# +82793 mm at 9° (not moderate: the effort limit of left_ankle_Z at 0.175 s cut the
# command; at 8° -11.3 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40, middle_lumbar_Z: 30},
# middle_lumbar_X at 0.5 Hz: +190 mm at 8° (not moderate: the effort limit of
# left_ankle_X at 0.227 s cut the command; at 7° -30.2 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40, middle_lumbar_Z: 30},
# middle_lumbar_X at 1 Hz: +74278 mm at 3° (not moderate: the effort limit of
# left_ankle_X at 0.109 s cut the command; at 2° -30.7 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40, middle_lumbar_Z: 30},
# right_hip_X at 0.5 Hz: +17360 mm at 27° (not moderate: the effort limit of
# left_ankle_X at 0.228 s cut the command; at 26° -27.8 mm).
#
# Not enough: posture {right_knee_Z: 60, right_hip_Z: 40, middle_lumbar_Z: 30},
# right_hip_X at 1 Hz: +272184 mm at 14° (not moderate: the effort limit of left_ankle_X
# at 0.115 s cut the command; at 13° -26.3 mm).
#
# Checked (margin 3 mm): invariance control welded: balanced, ZMP left the sole: False;
# on the ground: balanced, max tilt 0.036° (asked < 0.5°), CoP within 0.2 mm of the ZMP.
#
# Note: the stance ankle's effort limits in the URDF (left_ankle_X, roll: 20 N·m;
# left_ankle_Z, pitch: 126 N·m) bound the ZMP the applied torque can reach: each
# motion's runs above that did not exit moderately cut one of them and came apart (the
# foot unloaded).
#
# Note: the sole is from the foot's visual mesh: the model has no collision geometry.
name: human_description_one_leg
robot:
  name: human_description
  model_file: package://example-robot-data/robots/human_description/robots/human.urdf
  stance_foot_body: left_foot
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
  amplitude_deg: {middle_lumbar_Z: 27}
  frequency_hz: {middle_lumbar_Z: 0.5}
  offset_deg: &posture {left_hip_Z: -0.059151, left_hip_X: 0.629083, left_hip_Y: 0.364402, left_knee_Z: 0.148247, left_ankle_Z: -0.246868, left_ankle_X: -4.98972, middle_lumbar_Z: 30, middle_lumbar_X: -0.625529, middle_thoracic_Z: -0.011688, middle_thoracic_X: -0.14983, middle_thoracic_Y: -0.006486, middle_cervical_Z: -0.0034, middle_cervical_X: -0.047052, middle_cervical_Y: -0.005388, left_clavicle_joint_X: 0.098274, left_shoulder_Z: -0.006025, left_shoulder_X: 0.075298, left_shoulder_Y: -0.001406, left_elbow_Y: -0.00069, left_wrist_Z: -0.000391, left_wrist_X: 0.004883, right_clavicle_joint_X: -0.089894, right_shoulder_Z: -0.006025, right_shoulder_X: -0.075297, right_shoulder_Y: 0.001406, right_elbow_Y: 0.00069, right_wrist_Z: -0.000391, right_wrist_X: -0.004883, right_hip_Z: 40, right_hip_X: -0.301736, right_hip_Y: -0.07843, right_knee_Z: 60, right_ankle_Z: 0.000225, right_ankle_X: 0.001713}
start_on_reference: true
initial_q_deg: *posture
duration_s: 4.0
