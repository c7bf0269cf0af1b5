# A 6-joint curvate arm on the chained octagon. As the seed did for 6 joints (section 4.8.11)
# the generalization is doubled (C 128); M 30000 as in Table 4.1; ratchet on and the critics'
# cone widened to 135 deg as for the 9-joint arm (see seed_9joint_uncurl.yaml).
artforms:
  num_joints: 6
  linkages: [6.1667, 6.1667, 6.1667, 6.1667, 6.1667, 6.1667]
  home_posture_deg: [90.0, 150.0, 150.0, 150.0, 150.0, 150.0]
  min_joints_deg: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
  max_joints_deg: [210.0, 210.0, 210.0, 210.0, 210.0, 210.0]
  ratchet: true
  general: 128
  quantization_hand: 0.04
  quantization_joint_deg: 0.8
  memsize: 30000
  eta: 0.5
  constraints: 5
  kv: [1.0, 1.0, 1.0, 1.0, 1.0]
  lambda: 0.5
  heuristic_mode: 6
  phi_0_deg: 0.0
  phi_90_deg: 135.0
  acura: 1.0
  max_passes: 1000
  restart_mode: 1
  target_file_name: targets_8.tgt
