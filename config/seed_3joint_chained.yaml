# Seed §4.4, Fig. 4.4: chained trajectories with the curvate postural constraint.
# 3 joints, links 10/12/15 (Appendix F ARM.INI), P4 = (C 64, q_h 4, q_j 8, M 20000).
# Eight targets of our choosing inside the curvate arm's reach (see config/targets_8.tgt):
# an octagon of radius 9 lu centred at (0, 22), visited as a star (every third vertex), so
# path segments are ~16.6 lu long, cross the workspace and change direction by 135 deg.
artforms:
  num_joints: 3
  linkages: [10.0, 12.0, 15.0]
  home_posture_deg: [90.0, 120.0, 120.0]
  min_joints_deg: [10.0, 10.0, 10.0]
  max_joints_deg: [210.0, 210.0, 210.0]
  ratchet: false   # the 3-joint figures isolate the postural constraint; ratchet is for long chains (4.4.1.1)
  general: 64
  quantization_hand: 0.04
  quantization_joint_deg: 0.8
  memsize: 20000
  tapered: rectangular
  eta: 0.5
  constraints: 5
  kv: [1.0, 1.0]
  lambda: 0.5
  heuristic_mode: 6
  phi_0_deg: 0.0
  phi_90_deg: 90.0
  acura: 1.0
  max_passes: 1000
  practices: 1
  restart_mode: 1
  target_file_name: targets_8.tgt
