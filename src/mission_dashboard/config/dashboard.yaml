# Default parameters of the dashboard node, generated from DashboardParams by
# tools/write_params_files.py (`make params`): edit the dataclass, not this file.
# The section is a wildcard, so it matches the node in any namespace.
#   ros2 run mission_dashboard dashboard --ros-args --params-file \
#     $(ros2 pkg prefix mission_dashboard)/share/mission_dashboard/config/dashboard.yaml
/**/dashboard:
  ros__parameters:
    # agent names (namespaces), in allocations order (read-only: set at startup)
    agents: [robot1, robot2]
    # side of the square world (m) drawn when no map comes on the map topic (read-only: set at
    # startup)
    world_size: 4.0
    # frame of task poses and tasks/add (read-only: set at startup)
    frame_id: map
    # per agent, in agents order: 'odom' (nav_msgs/Odometry in the map frame) or 'amcl_pose'
    # (Nav2's PoseWithCovarianceStamped); empty = odom for all (read-only: set at startup)
    pose_sources: []
    # address the web server binds; anything but loopback needs token or token_file (read-only: set
    # at startup)
    host: 127.0.0.1
    # TCP port of the web server (0 = any free port) (read-only: set at startup)
    port: 8080
    # token every command request must carry (X-Dashboard-Token); empty on loopback = a new one per
    # run, written into the page it serves (read-only: set at startup)
    token: ''
    # file holding the token (wins over token); empty = none (read-only: set at startup)
    token_file: ''
    # commands per second the page may send (a burst of as many); more get 429 and count as
    # rejected/dashboard:flood
    command_rate: 5.0
    # seconds a command waits for the task server's answer (then 504) (read-only: set at startup)
    answer_timeout: 3.0
    # least seconds between two updates sent to a page (changes in between are coalesced) and
    # between two reads of a robot's pose (read-only: set at startup)
    update_period: 0.2
    # largest side (cells) of the occupancy grid sent to the page (coarser by max pooling) (read-
    # only: set at startup)
    map_cells: 256
