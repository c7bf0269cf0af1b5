# A ROS 2 parameter file for a run against a real arm (`artforms run --driver external`): the
# arm's settings written once, read by every node the run starts and by the run itself.
#
#   artforms run --driver external --config my_arm.yaml --namespace /arm --bridge --hand-fk \
#       --params-file config/ros_params_real_arm.yaml
#
# Here: a ros2_control robot in /arm whose joint_state_broadcaster publishes /joint_states,
# commanded through a forward position controller, with no hand sensor (hand_fk computes the
# hand from the joint states). The joint mapping between the robot's convention and the
# planner's (joint_directions, joint_offsets_deg) is part of the configuration file, not of
# this one (`artforms config --joint-names ...` writes both).
#
# What the run reads from here when its command line does not say it: joint_names and
# hand_type (as PRIM gets them: its section over /**) and joint_states_topic (as hand_fk gets
# it); `artforms check-driver`, PRIM's joint_states, the recorder and the Foxglove relay then
# follow them. Section names are fully qualified: /arm/hand_fk is hand_fk in /arm (a section
# `hand_fk:` is the node in the root namespace only). A node ignores wildcard names it does not
# declare (one log line); a misspelt name in its own section stops it with an error naming it.
/**:
  ros__parameters:
    joint_names: [shoulder, elbow, wrist]   # the arm's joints, base to hand, as the driver names them
    hand_type: point_stamped                # what hand_fk publishes and PRIM reads (point, point_stamped, pose_stamped)
/arm/hand_fk:
  ros__parameters:
    joint_states_topic: /joint_states       # where the driver publishes (a joint_state_broadcaster: /joint_states)
    frame_id: base_link                     # frame of the stamped hand
/arm/joint_command_bridge:
  ros__parameters:
    output: forward                         # std_msgs/Float64MultiArray (trajectory: JointTrajectory)
    controller_joints: [elbow, wrist, shoulder]   # the controller's own joint order (its 'joints' parameter)
    clamp_to_limits: true                   # commands clamped to the configuration's joint stops
