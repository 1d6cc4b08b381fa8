# Parameters of every node of the default mission (ROS 2 params-file format): a seeded random
# 2-agent x 3-task mission in a 4 m world, the shipped policy, the paper's setting scaled by 4
# (step per decision 0.185 x 4 = 0.74 m = speed 1.48 m/s / decision_rate 2 Hz).
#
# Read by the one-process `mission` (mission_planner) and by launch/mission.launch.py; for
# separate processes pass it to each node:
#   ros2 run task_server task_server --ros-args --params-file mission.yaml
#   ros2 run agent_sim agent --ros-args -r __ns:=/robot1 -r allocations:=/allocations \
#     --params-file mission.yaml -p start_x:=1.0 -p start_y:=2.0
#   ros2 run mission_planner planner --ros-args --params-file mission.yaml
#
# Every section is a wildcard (`/**/<node>`, `/**`) and the shared `/**` section comes last, so a
# `-p NAME:=VALUE` given after the file overrides any value here: rclpy applies the sections in
# the order their names first appear, and command-line -p values join the `/**` section.
# Per-agent values (start_x, start_y, seed) come from the mission: `mission` and the launch
# file compute them from the task_server section (see mission_planner.mission_main).

/**/task_server:
  ros__parameters:
    # Mission YAML file; empty = a seeded random mission of random_tasks tasks.
    mission_file: ''
    random_tasks: 3
    seed: 0
    task_radius: 0.05
    # Hz at which costs are recomputed (published when they changed).
    cost_rate: 10.0
    # SQLite file keeping the mission across restarts; empty = in memory.
    database: ''

/**/agent:
  ros__parameters:
    # m/s: the 0.74 m step per decision at 2 Hz.
    speed: 1.48
    odom_rate: 50.0
    # Seconds a wander heading is held: one decision period.
    wander_period: 0.5
    position_noise: 0.0

/**/planner:
  ros__parameters:
    # Regular decisions per second (inputs that change the reduced state also decide).
    decision_rate: 2.0
    # 'learned' (policy_file, or the shipped policy for the agent and task count) or 'greedy'.
    policy: learned
    policy_file: ''
    encoding: order
    # 'none': no usable policy stops the planner at startup; 'greedy': decide greedy instead.
    fallback: none
    # Decide at once on 'urgent' input changes (an agent dropping out or back, the task count),
    # on 'all' reduced-state changes (task done, cost levels too) or 'none' (timer only).
    event_decisions: urgent
    goal_retry_s: 1.0
    # Decisions without task progress before greedy takes over (0 = no watchdog).
    livelock_steps: 20

# Shared by all nodes (each node reads the names it declares).
/**:
  ros__parameters:
    # Agent names (namespaces), in cost-matrix row and allocations order.
    agents: [robot1, robot2]
    # Side of the square world (m).
    world_size: 4.0
    # Frame of task poses, odometry, goal poses and markers.
    frame_id: map
    # An agent whose odometry is older (s) is unavailable (planner) / accrues no dwell (server).
    odom_timeout: 1.0
