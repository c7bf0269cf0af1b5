# Seed section 5.3/5.5, Figs. 5.4/5.5: obstacle avoidance by a learned constraint field.
# A 4-joint curvate arm learns the chained octagon for 200 segments; then an exterior obstacle
# (on the convex side of the arm, where its second elbow passes) is presented to the retina
# (R-CMAC). Elbows that come near it adjust the K vector around their joint by g*(+1,-1,+1) in
# the K-CMAC, so those joints open and the elbows swing inward, while the hand still draws the
# same straight paths (the direction-cosine input cannot bend the hand path, section 5.4).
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
  max_passes: 500
  restart_mode: 1
  target_file_name: targets_8.tgt
  obstacles: [[-16.5, 8.0]]
  obstacle_radius: 1.5
  obstacle_onset: 200
  retina_general: 64
  retina_quantization: 0.125
  retina_threshold: 0.5
  k_gain: 0.1
