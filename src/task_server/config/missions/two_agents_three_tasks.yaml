# A plain 2-agent x 3-task mission in the default 4 m world (the paper's setting scaled by 4):
# distance-only costs, no dwell, no time windows, no coupling.
# Run: task_server --ros-args -p mission_file:=two_agents_three_tasks.yaml
world_size: 4.0
agents:
  - {name: robot1, x: 0.5, y: 0.5, speed: 1.48}
  - {name: robot2, x: 3.5, y: 0.5, speed: 1.48}
tasks:
  - {name: north_west, x: 0.8, y: 3.2}
  - {name: centre, x: 2.0, y: 2.0}
  - {name: east, x: 3.4, y: 1.8}
