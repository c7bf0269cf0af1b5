# A ROS 2 parameter file for the whole hierarchy (one file for every node):
#
#   servo_sim     --ros-args --params-file config/ros_params_example.yaml
#   artforms_prim --ros-args --params-file config/ros_params_example.yaml
#   task_sim      --ros-args --params-file config/ros_params_example.yaml
#   (ros2 run artforms_ros <node> --ros-args --params-file ... on a distribution; launch files take it
#   as parameters=[...])
#
# The wildcard section goes to every node: configuration parameters (`artforms params`) and
# parameters some nodes have (output_dir: PRIM and TASK); a node ignores names there that it does
# not declare, with one log line. The per-node sections (by node name; add the namespace,
# /arm_left/artforms_prim, for several arms) hold each node's own parameters; a misspelt name in
# them stops that node with an error naming it. This file is not a configuration file
# (config_file takes those, e.g. seed_3joint_chained.yaml). For a run against a real arm
# (`artforms run --driver external`), see ros_params_real_arm.yaml.
/**:
  ros__parameters:
    config_file: seed_3joint_chained.yaml   # the base configuration; the values below override it
    joint_names: [joint_1, joint_2, joint_3]
    seed: 1                                 # cmac_seed follows it
    acura: 1.0                              # lu
    output_dir: runs/params_example         # PRIM: metrics.csv, memory.npz, summary.json; TASK: task.json
artforms_prim:
  ros__parameters:
    step_timeout: 0.25          # s
    autosave_period: 2.0        # s
    marker_scale: 0.01          # m per lu in RViz
    hand_type: point
servo_sim:
  ros__parameters:
    plant: dynamic
    publish_clock: false        # one /clock per domain at most
    feedforward_file: runs/params_example/servo_feedforward.npz
task_sim:
  ros__parameters:
    segments: 100
    progress_every: 10
