# A 4-joint curvate arm on the chained octagon (seed Table 4.1 / Table 5.1 used 4 joints too).
# Links 9 lu each (reach 36); P = (C 64, q_h 4, q_j 8, M 20000) as for 3 joints.
artforms:
  num_joints: 4
  linkages: [9.0, 9.0, 9.0, 9.0]
  home_posture_deg: [90.0, 130.0, 130.0, 130.0]
  min_joints_deg: [10.0, 10.0, 10.0, 10.0]
  max_joints_deg: [210.0, 210.0, 210.0, 210.0]
  ratchet: false
  general: 64
  quantization_hand: 0.04
  quantization_joint_deg: 0.8
  memsize: 20000
  eta: 0.5
  constraints: 5
  kv: [1.0, 1.0, 1.0]
  lambda: 0.5
  heuristic_mode: 6
  phi_0_deg: 0.0
  phi_90_deg: 90.0
  acura: 1.0
  max_passes: 1000
  restart_mode: 1
  target_file_name: targets_8.tgt
