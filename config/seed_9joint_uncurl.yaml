# Seed §4.8.13, Figs. 4.21-4.23: a 9-joint arm started tightly folded (joints between 30 and
# 200 deg, i.e. kinked and with reversed curvature) uncurls to the curvate (equal-angle)
# posture during the first pass, with joint-stop ratcheting, and then repeats consistent
# trajectories. P = (C 128, q_h 4, q_j 8, M 44000) as the seed chose for 9 joints.
# Links of 4 lu (reach 36); the same eight targets as the 3-joint runs.
artforms:
  num_joints: 9
  linkages: [4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0]
  home_posture_deg: [90.0, 30.0, 200.0, 40.0, 190.0, 30.0, 200.0, 60.0, 180.0]
  min_joints_deg: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
  max_joints_deg: [210.0, 210.0, 210.0, 210.0, 210.0, 210.0, 210.0, 210.0, 210.0]
  ratchet: true
  general: 128
  quantization_hand: 0.04
  quantization_joint_deg: 0.8
  memsize: 44000
  tapered: rectangular
  eta: 0.5
  constraints: 5
  kv: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  lambda: 0.5
  heuristic_mode: 6
  phi_0_deg: 0.0
  # The critics' cone is widened to 135 deg (ARM.INI's example is the loosest, cos = -1, i.e.
  # 180 deg). With the 90 deg cone of the 3-joint runs the folded 9-joint arm often gets caught
  # in a kinked posture on the ratchet stops, orbiting a target it can no longer approach
  # monotonically (the Lyapunov counter-example of section 4.9); measured: 4 of 12 runs over
  # lambda x cmac_seed recovered at 90 deg, 4 of 4 completed every segment from the first pass
  # at 135 deg (docs/reproduction.md).
  phi_90_deg: 135.0
  acura: 1.0
  max_passes: 300
  practices: 1
  restart_mode: 1
  max_steps_per_segment: 600
  target_file_name: targets_8.tgt
