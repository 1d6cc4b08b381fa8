# Default parameters of the planner node (ROS 2 params-file format).
#   ros2 run mission_planner planner --ros-args --params-file planner.yaml
# The section is a wildcard (`/**/planner`) so that a `-p NAME:=VALUE` after the file wins.
/**/planner:
  ros__parameters:
    # Agent names (namespaces: <agent>/odom and <agent>/goal_pose), in cost-matrix row order.
    agents: [robot1, robot2]
    # Regular decisions per second; an input that changes the reduced state decides at once.
    decision_rate: 2.0
    # 'learned' (policy_file, or the shipped policy for the agent and task count) or 'greedy'.
    policy: learned
    # Policy file (.npz); empty = the shipped policy of `encoding` for the agent/task count.
    policy_file: ''
    encoding: order
    # 'none': a missing/corrupt/mismatched policy or an uncovered task count stops the planner
    # at startup (exit code 2, one line naming the file and problem); 'greedy': decide greedy.
    fallback: none
    # Side of the world (m): costs are divided by it before the policy sees them.
    world_size: 4.0
    # Frame of task poses, goal poses and markers; odom_frame_id '' = the same frame.
    frame_id: map
    odom_frame_id: ''
    # Send a goal again when its agent made no progress toward it for this long (s).
    # Decide at once on 'urgent' input changes (an agent dropping out or back, the task count),
    # on 'all' reduced-state changes (task done, cost levels too) or 'none' (timer only).
    event_decisions: urgent
    goal_retry_s: 1.0
    # An agent whose odometry is older (s) is unavailable; it rejoins when odometry resumes.
    odom_timeout: 1.0
    # Decisions without task progress before the live-lock watchdog switches to greedy.
    livelock_steps: 20
    # Per-topic input limit (Hz); faster input is rejected as a flood.
    max_input_rate: 2000.0
