# Default parameters of the planner node, generated from PlannerParams by
# tools/write_params_files.py (`make params`): edit the dataclass, not this file.
# The section is a wildcard, so it matches the node in any namespace.
#   ros2 run mission_planner planner --ros-args --params-file \
#     $(ros2 pkg prefix mission_planner)/share/mission_planner/config/planner.yaml
/**/planner:
  ros__parameters:
    # agent names (namespaces), in cost-matrix row order (with a fleet: its names) (read-only: set
    # at startup)
    agents: [robot1, robot2]
    # the fleet inline, as YAML: a list of agents {name, pose_source, speed, capabilities, x, y}
    # (the /** section of a params file); agents, pose_sources and speeds come from it; empty =
    # none (read-only: set at startup)
    fleet: ''
    # a fleet file: a mission file (its agents section) or a file with only agents: [{name,
    # pose_source, speed, capabilities, x, y}, ...]; agents, pose_sources and speeds come from it;
    # empty = none (read-only: set at startup)
    fleet_file: ''
    # regular decisions per second (inputs that change the reduced state also decide)
    decision_rate: 2.0
    # 'learned' (policy_file or the shipped policy; the learned fleet layer where none covers the
    # fleet shape), or a peer planner: greedy, hungarian, auction, auction_ls, optimal, fleet,
    # ortools (ortools: with the optional ortools package) (read-only: set at startup)
    policy: learned
    # policy file (.npz); empty = the shipped policy for the agent and task count (read-only: set
    # at startup)
    policy_file: ''
    # encoding of the shipped policy to load (and expected of policy_file) (read-only: set at
    # startup)
    encoding: order
    # 'none': no usable policy is a startup error; 'greedy': decide greedy instead (read-only: set
    # at startup)
    fallback: none
    # side of the world (m); costs are divided by it for the policy (read-only: set at startup)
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
    # frame of task poses, goal poses and markers (read-only: set at startup)
    frame_id: map
    # frame odometry poses must be in; empty = frame_id (read-only: set at startup)
    odom_frame_id: ''
    # send the goal again when its agent made no progress toward it for this long (s)
    goal_retry_s: 1.0
    # per agent, in agents order: 'auto' (Nav2's NavigateToPose action where nav2_msgs is
    # importable and the robot's action server answers, else goal_pose), 'topic' (goal_pose) or
    # 'action'; empty = auto for all (read-only: set at startup)
    goal_interfaces: []
    # an agent whose pose is fresh (an amcl_pose one: whatever its pose age) and that made no
    # progress toward its goal for this long (s) is stuck: masked out until it moves again, its
    # task to the others (0 = never)
    stuck_timeout_s: 5.0
    # seconds a stuck agent's pair with its task stays penalised: forbidden while another available
    # agent may do the task, else its cost + one world side
    stuck_penalty_s: 30.0
    # an agent whose odometry is older (s) is unavailable until it resumes
    odom_timeout: 1.0
    # per agent, in agents order: 'odom' (nav_msgs/Odometry in the map frame) or 'amcl_pose'
    # (Nav2's PoseWithCovarianceStamped); empty = odom for all (read-only: set at startup)
    pose_sources: []
    # seconds after which an amcl_pose agent without a new pose is stale; 0 = never (AMCL publishes
    # only when the robot moves: an idle robot is silent; one with a goal that sends no pose is
    # stuck after the planner's stuck_timeout_s)
    amcl_pose_timeout: 0.0
    # decide at once on 'urgent' input changes (an agent's availability, the task count; a task
    # done for a route planner), on 'all' reduced-state changes (also task done, cost levels), or
    # 'none'
    event_decisions: urgent
    # decisions without task progress before greedy takes over (0 = no watchdog)
    livelock_steps: 20
    # per-topic limit (Hz) on every subscription; excess is rejected as flood
    max_input_rate: 2000.0
    # the agents' modelled speed (m/s), a fleet agent's without one of its own: the route planners'
    # step is speed / decision_rate
    agent_speed: 1.48
    # a task's completion radius (m), for the route planners (read-only: set at startup)
    task_radius: 0.05
    # the observer (Fig. 2) corrects every policy's costs by the speed factor of each agent and the
    # progress factor of each region, learned from odometry (off: it still learns and predicts, the
    # costs stay nominal)
    model_correction: true
    # the observer's gain K in (0, 1): an agent's old progress samples decay by 1 - K per new
    # sample of it (about 1 / K samples per agent are remembered)
    model_gain: 0.01
    # a progress sample counts at most this factor (> 1) away from the model: bounds what one
    # outlier (a stop, a pose jump) moves the estimate
    model_clip: 3.0
    # the observer's regions per side of the world (progress factor each) (read-only: set at
    # startup)
    model_grid: 4
    # samples' worth of prior pulling each region's factor to 1 (read-only: set at startup)
    model_region_prior: 0.5
    # the observer's model on disk (JSON): read at start when it exists, written when the mission
    # completes and at shutdown, so a restarted planner goes on from what it learned of the world
    # (empty = none) (read-only: set at startup)
    model_file: ''
    # learn from the operator's overrides (a new pin against the planner's choice, a forbid): a
    # learned per-(agent, region) preference term on every policy's costs and human-reward Q
    # updates of the learned policy (off: neither)
    guided_learning: true
    # directory the adapted policy is written to as <base>.guided-<N>.npz (next free N, never a
    # shipped file) on operator/save_policy and at shutdown; empty =
    # $ROS_HOME/mission_planner/policies (ROS_HOME defaults to ~/.ros)
    guided_policy_dir: ''
    # the task topics may disagree on the task count this long (s) before the planner re-subscribes
    # them (also done when a publisher of them goes away)
    resync_timeout: 3.0
