# Default parameters of the task_server node (ROS 2 params-file format).
# ros2 run task_server task_server --ros-args --params-file task_server.yaml
task_server:
  ros__parameters:
    # Agent names (namespaces: <agent>/odom is subscribed); cost matrix rows in this order.
    agents: [robot1, robot2]
    # Mission YAML file (absolute, relative to the working directory, or a file name in this
    # package's config/missions); empty = a random mission of random_tasks tasks from seed.
    mission_file: ''
    random_tasks: 3
    seed: 0
    # Side of the square world (m), used by the random mission (paper's unit square x 4).
    world_size: 4.0
    # Frame of task poses; odometry and tasks/add must be in this frame.
    frame_id: map
    # Completion radius (m) of random and added tasks; minimum radius of mission-file tasks.
    task_radius: 0.05
    # Hz at which costs are recomputed (and republished when they changed).
    cost_rate: 10.0
    # Temporal cost weights (0 = the paper's distance-only cost).
    wait_weight: 0.0
    lateness_weight: 0.0
    dwell_weight: 0.0
    # SQLite file keeping the mission across restarts; empty = in memory.
    database: ''
    # An agent whose odometry is older than this (s) stops accumulating dwell.
    odom_timeout: 1.0
    # Flood limits (Hz): per odom topic and allocations; tasks/add.
    max_message_rate: 1000.0
    max_add_rate: 20.0
