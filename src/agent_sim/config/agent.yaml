# Default parameters of the agent node (ROS 2 params-file format). The key matches an `agent`
# node in any namespace (/robot1/agent, /robot2/agent, ...); per-agent values (start_x, start_y,
# seed, agent_name) are given with -p or in a `/robot1/agent:` section of their own.
# ros2 run agent_sim agent --ros-args -r __ns:=/robot1 -r allocations:=/allocations \
#   --params-file agent.yaml -p start_x:=0.5 -p start_y:=0.5
/**/agent:
  ros__parameters:
    # Speed (m/s) driving to the goal and wandering: the paper's 0.185 step x 4 m at 2 Hz.
    speed: 1.48
    start_x: 0.0
    start_y: 0.0
    # Hz at which the agent moves (speed / odom_rate per tick) and publishes odom.
    odom_rate: 50.0
    frame_id: map
    child_frame_id: base_link
    # Std dev (m) of the noise on the published position (0 = exact).
    position_noise: 0.0
    seed: 0
    # Side (m) of the square world the agent wanders in.
    world_size: 4.0
    # Seconds a random wander heading is held (one planner decision period at 2 Hz).
    wander_period: 0.5
    # All agent names in allocations order; this agent is agent_name, or its namespace.
    agents: [robot1, robot2]
    agent_name: ''
    max_message_rate: 1000.0
