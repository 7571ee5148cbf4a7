# Aldebaran Romeo (small) as published, on one foot (l_sole), the other leg lifted, a
# slow motion; written by scripts/make_robot_scenarios.py.
#
# Gains: the thesis's (kp 5, kd 2.5: a bandwidth of 2.2 rad/s), not a real servo's, by
# measurement (`drake-ivc run romeo_one_leg --set controller.bandwidth_rad_s=W --set
# controller.damping_ratio=1 --json`, welded and with robot.contact=ground): at 22°, W
# 10/20/30 rad/s: nominal's ZMP 5.1 mm off at each; invariance welded
# balanced/balanced/would_tip (1.70 s), on the ground fell (foot_tipped 3.81 s,
# foot_unloaded 2.46 s, 0.56 s). At these gains invariance control holds (below). A
# search for another motion at 20 rad/s (make_robot_scenarios.py --bandwidth-rad-s 20)
# has not been run yet.
#
# Posture: `drake-ivc pose` with --fix RKneePitch=60 --fix RHipPitch=-40 (CoM 1.0 mm
# from the sole's centroid, lowest moving link 68 mm up).
#
# Motion: TrunkYaw in phase at 1 Hz; the amplitude is the smallest whole degree with
# nominal control's ZMP at least 5 mm off the sole, welded (doubling from 2°, then
# bisection). Tried: 2° -> -29.7 mm, 4° -> -26.0 mm, 8° -> -18.6 mm, 16° -> -4.5 mm, 32°
# -> +38.6 mm, 24° -> +145.2 mm, 20° -> +2.0 mm, 22° -> +5.1 mm, 21° -> +3.6 mm.
#
# Not enough: RHipRoll at 0.5 Hz reached -17.3 mm (at 14°, the limits).
#
# Not enough: RHipRoll at 1 Hz reached -5.9 mm (at 14°, the limits).
#
# Not enough: LShoulderPitch, RShoulderPitch at 0.5 Hz reached -25.5 mm (at 82°, the
# limits).
#
# Not enough: LShoulderPitch, RShoulderPitch at 1 Hz: +488 mm at 47° (not moderate).
#
# Not enough: TrunkYaw at 0.5 Hz reached -7.7 mm (at 44°, the limits).
#
# Checked (margin 3 mm): invariance control welded: balanced, ZMP left the sole: False;
# on the ground: balanced, max tilt 0.075° (asked < 0.5°), CoP within 2.8 mm of the ZMP.
name: romeo_one_leg
robot:
  name: romeo
  model_file: package://example-robot-data/robots/romeo_description/urdf/romeo_small.urdf
  stance_foot_body: l_sole
  sole_polygon: []                 # from the foot's collision geometry
  fall_rule: link_below_ground
  torque_limits: model             # the URDF's <limit effort>
zmp:
  method: wrench                   # the links' real inertias
controller:
  margin_m: 0.003                  # kept inside every edge, m
reference:                         # q_des,i = A_i sin(2π f_i t) + c_i
  amplitude_deg: {TrunkYaw: 22}
  frequency_hz: {TrunkYaw: 1}
  offset_deg: &posture {NeckYaw: 0.006566, NeckPitch: -0.006729, HeadPitch: -0.001519, HeadRoll: -0.003208, LHipYaw: -0.427166, LHipRoll: 1.49775, LHipPitch: 0.2467, LKneePitch: 0.650772, LAnklePitch: 1.06158, LAnkleRoll: 8.11299, RHipYaw: 0.310316, RHipRoll: 0.707284, RHipPitch: -40, RKneePitch: 60, RAnklePitch: -0.000596, RAnkleRoll: 0.014758, TrunkYaw: 0.239661, LShoulderPitch: -0.034847, LShoulderYaw: 0.107342, LElbowRoll: 0.000244, LWristRoll: 9.1e-05, LWristYaw: 0.003282, LWristPitch: -0.000607, RShoulderPitch: 0.000343, RShoulderYaw: 0.113478, RElbowRoll: 7.1e-05, RElbowYaw: 0.029238, RWristRoll: 0.000161, RWristYaw: 0.003324, RWristPitch: -0.000606}
start_on_reference: true
initial_q_deg: *posture
duration_s: 4.0
