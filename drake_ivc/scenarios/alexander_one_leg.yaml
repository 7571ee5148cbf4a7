# Alexander v1 (lower body) as published, on one foot (LEFT_FOOT), the other leg lifted,
# a slow motion; written by scripts/make_robot_scenarios.py.
#
# Gains: the thesis's (kp 5, kd 2.5: a bandwidth of 2.2 rad/s), not a real servo's, by
# measurement (`drake-ivc run alexander_one_leg --set controller.bandwidth_rad_s=W --set
# controller.damping_ratio=1 --json`, welded and with robot.contact=ground): at 15°, W
# 10/20/30 rad/s: nominal's ZMP 6.9 mm off at each; invariance welded balanced (final
# tracking error 31°)/fell 3.52 s/fell 3.41 s (link_below_ground), on the ground fell
# (3.97 s, 1.06 s, 1.57 s). At these gains invariance control holds (below). A search
# for another motion at 20 rad/s (make_robot_scenarios.py --bandwidth-rad-s 20) has not
# been run yet.
#
# Posture: `drake-ivc pose` with --fix RIGHT_KNEE_Y=60 --fix RIGHT_HIP_Y=-40 (CoM 1.0 mm
# from the sole's centroid, lowest moving link 79 mm up).
#
# Motion: RIGHT_HIP_X in phase at 0.5 Hz; the amplitude is the smallest whole degree
# with nominal control's ZMP at least 5 mm off the sole, welded (doubling from 2°, then
# bisection). Tried: 2° -> -37.0 mm, 4° -> -30.7 mm, 8° -> -17.7 mm, 16° -> +10.6 mm,
# 12° -> -3.7 mm, 14° -> +3.4 mm, 15° -> +7.0 mm.
#
# Checked (margin 3 mm): invariance control welded: balanced, ZMP left the sole: False;
# on the ground: balanced, max tilt 0.073° (asked < 0.5°), CoP within 3.3 mm of the ZMP.
#
# Note: no upper body: the swing leg's abduction is the motion.
name: alexander_one_leg
robot:
  name: alexander
  model_file: package://example-robot-data/robots/alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf
  stance_foot_body: LEFT_FOOT
  sole_polygon: []                 # from the foot's collision geometry
  fall_rule: link_below_ground
  torque_limits: model             # the URDF's <limit effort>
zmp:
  method: wrench                   # the links' real inertias
controller:
  margin_m: 0.003                  # kept inside every edge, m
reference:                         # q_des,i = A_i sin(2π f_i t) + c_i
  amplitude_deg: {RIGHT_HIP_X: -15}
  frequency_hz: {RIGHT_HIP_X: 0.5}
  offset_deg: &posture {SPINE_Z: -0.024323, LEFT_HIP_X: -1.86223, LEFT_HIP_Z: -1.89054, LEFT_HIP_Y: 0.197776, LEFT_ANKLE_Y: -1.61278, LEFT_ANKLE_X: 10.0797, RIGHT_HIP_X: 2.19392, RIGHT_HIP_Z: 1.30676, RIGHT_HIP_Y: -40, RIGHT_KNEE_Y: 60, RIGHT_ANKLE_Y: -0.007347, RIGHT_ANKLE_X: 0.018813}
start_on_reference: true
initial_q_deg: *posture
duration_s: 4.0
