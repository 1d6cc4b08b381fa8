# The default mission, for every node (ROS 2 params-file format): a seeded random 2-agent x
# 3-task mission in a 4 m world, decided by the shipped policy. Every value here is the node's
# default (a test keeps it so): the file says which values make up the default mission and how
# they are shared. Descriptions: `<executable> --help`, or the parameter dataclasses.
#
# Read by the one-process `mission` and launch/mission.launch.py; for separate processes:
#   ros2 run mission_planner planner --ros-args --params-file \
#     $(ros2 pkg prefix mission_planner)/share/mission_planner/config/mission.yaml
#
# The sections are wildcards (`/**/<node>`, `/**`), so a `-p NAME:=VALUE` after the file wins.
# Per-agent values (start_x, start_y, seed) come from the task server's mission: `mission` and
# the launch file compute them from the task_server section.

/**/task_server:
  ros__parameters:
    mission_file: ''
    random_tasks: 3
    seed: 0
    task_radius: 0.05
    cost_rate: 10.0
    database: ''

/**/agent:
  ros__parameters:
    # The paper's 0.185 step x 4 m per decision at 2 Hz.
    speed: 1.48
    odom_rate: 50.0
    # One decision period.
    wander_period: 0.5
    position_noise: 0.0

/**/planner:
  ros__parameters:
    decision_rate: 2.0
    policy: learned
    policy_file: ''
    encoding: order
    fallback: none
    event_decisions: urgent
    goal_retry_s: 1.0
    livelock_steps: 20

# Shared by all nodes (each node reads the names it declares).
/**:
  ros__parameters:
    agents: [robot1, robot2]
    world_size: 4.0
    frame_id: map
    odom_timeout: 1.0
