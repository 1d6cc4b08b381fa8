# Default parameters of the agent node, generated from AgentConfig by
# tools/write_params_files.py (`make params`): edit the dataclass, not this file.
# The section is a wildcard, so it matches the node in any namespace.
#   ros2 run agent_sim agent --ros-args --params-file \
#     $(ros2 pkg prefix agent_sim)/share/agent_sim/config/agent.yaml
# Run it in the agent's namespace: add -r __ns:=/robot1 -r allocations:=/allocations;
# per-agent values (start_x, start_y, seed, agent_name) go after the file with -p.
/**/agent:
  ros__parameters:
    # true speed (m/s) when driving to the goal and when wandering (the planner's agent_speed is
    # the modelled one)
    speed: 1.48
    # detour zones, 5 numbers each: x0, y0, x1, y1 (m), factor: inside the rectangle the agent
    # moves at factor x speed (factors multiply where zones overlap)
    detour_zones: []
    # start position x (m) (read-only: set at startup)
    start_x: 0.0
    # start position y (m) (read-only: set at startup)
    start_y: 0.0
    # Hz at which the agent moves and publishes odom
    odom_rate: 50.0
    # odom header frame; goal_pose must be in this frame
    frame_id: map
    # odom child frame (the twist is in it)
    child_frame_id: base_link
    # std dev (m) of the noise on the published position
    position_noise: 0.0
    # seed of the wander headings and the position noise (read-only: set at startup)
    seed: 0
    # side (m) of the square world the agent wanders in
    world_size: 4.0
    # [x_min, y_min, x_max, y_max] of the world frame without a map; empty = [0, 0, world_size,
    # world_size] (read-only: set at startup)
    world_bounds: []
    # map_server YAML (image, resolution, origin, ...) of the world; relative names are also looked
    # up in mission_planner/maps; empty = the map topic if one is published, else no map (read-
    # only: set at startup)
    map_file: ''
    # robot radius (m) the map is inflated by (read-only: set at startup)
    robot_radius: 0.2
    # cell side (m) of the path search grid; 0 = the map resolution, coarser on a large map (read-
    # only: set at startup)
    planning_resolution: 0.0
    # seconds a random wander heading is held
    wander_period: 0.5
    # all agent names, in allocations order (with a fleet: its names) (read-only: set at startup)
    agents: [robot1, robot2]
    # the fleet inline, as YAML: a list of agents {name, pose_source, speed, capabilities, x, y}
    # (the /** section of a params file); agents, pose_sources and speeds come from it; empty =
    # none (read-only: set at startup)
    fleet: ''
    # a fleet file: a mission file (its agents section) or a file with only agents: [{name,
    # pose_source, speed, capabilities, x, y}, ...]; agents, pose_sources and speeds come from it;
    # empty = none (read-only: set at startup)
    fleet_file: ''
    # this agent in agents; empty = the node namespace without the leading / (read-only: set at
    # startup)
    agent_name: ''
    # per-topic limit (Hz) on goal_pose and allocations; excess is rejected as flood
    max_message_rate: 1000.0
