# Default parameters of the task_server node, generated from TaskServerConfig by
# tools/write_params_files.py (`make params`): edit the dataclass, not this file.
# The section is a wildcard, so it matches the node in any namespace.
#   ros2 run task_server task_server --ros-args --params-file \
#     $(ros2 pkg prefix task_server)/share/task_server/config/task_server.yaml
/**/task_server:
  ros__parameters:
    # agent names (namespaces); cost matrix rows in this order (with a fleet: its names) (read-
    # only: set at startup)
    agents: [robot1, robot2]
    # the fleet inline, as YAML: a list of agents {name, pose_source, speed, capabilities, x, y}
    # (the /** section of a params file); agents, pose_sources and speeds come from it; empty =
    # none (read-only: set at startup)
    fleet: ''
    # a fleet file: a mission file (its agents section) or a file with only agents: [{name,
    # pose_source, speed, capabilities, x, y}, ...]; agents, pose_sources and speeds come from it;
    # empty = none (read-only: set at startup)
    fleet_file: ''
    # mission YAML file (relative paths are also looked up in the package config/missions); empty =
    # a seeded random mission (read-only: set at startup)
    mission_file: ''
    # number of tasks of the random mission (read-only: set at startup)
    random_tasks: 3
    # seed of the random mission (read-only: set at startup)
    seed: 0
    # side of the square world (m) of the random mission (a mission file gives its own); a task
    # must lie in the world, within its radius (read-only: set at startup)
    world_size: 4.0
    # [x_min, y_min, x_max, y_max] of the world frame without a map; empty = [0, 0, world_size,
    # world_size] (read-only: set at startup)
    world_bounds: []
    # map_server YAML (image, resolution, origin, ...) of the world; relative names are also looked
    # up in mission_planner/maps; empty = the map topic if one is published, else no map (read-
    # only: set at startup)
    map_file: ''
    # costs are path lengths on the map (false: straight lines on the same map, unreachable pairs
    # still inf) (read-only: set at startup)
    path_costs: true
    # robot radius (m) the map is inflated by (read-only: set at startup)
    robot_radius: 0.2
    # cell side (m) of the path search grid; 0 = the map resolution, coarser on a large map (read-
    # only: set at startup)
    planning_resolution: 0.0
    # frame of task poses; odometry and tasks/add must use it (read-only: set at startup)
    frame_id: map
    # completion radius (m) of random and added tasks; minimum radius of file tasks (read-only: set
    # at startup)
    task_radius: 0.05
    # Hz at which costs are recomputed (published if changed)
    cost_rate: 10.0
    # cost per second until a task time window opens
    wait_weight: 0.0
    # cost per second past a task deadline
    lateness_weight: 0.0
    # cost per second of dwell still to do
    dwell_weight: 0.0
    # SQLite file keeping the mission across restarts; empty = memory (read-only: set at startup)
    database: ''
    # seconds after which an agent without odometry stops accumulating dwell
    odom_timeout: 1.0
    # per agent, in agents order: 'odom' (nav_msgs/Odometry in the map frame) or 'amcl_pose'
    # (Nav2's PoseWithCovarianceStamped); empty = odom for all (read-only: set at startup)
    pose_sources: []
    # seconds after which an amcl_pose agent without a new pose is stale; 0 = never (AMCL publishes
    # only when the robot moves: an idle robot is silent; one with a goal that sends no pose is
    # stuck after the planner's stuck_timeout_s)
    amcl_pose_timeout: 0.0
    # per-topic limit (Hz) on odom and allocations; excess is rejected as flood
    max_message_rate: 1000.0
    # limit (Hz) on tasks/add; excess is rejected as flood
    max_add_rate: 20.0
    # limit (Hz) on each operator command topic (tasks/cancel, operator/assign, forbid, allow,
    # priority); excess is rejected as flood
    max_command_rate: 20.0
    # most tasks (mission and added); a tasks/add beyond it is rejected as too_many_tasks
    max_tasks: 100
