# A 2-agent x 3-task mission with the three constraint sets of the cost model:
# temporal (time windows, dwell), spatial (radius) and coupling (who may or should do a task).
# Times are seconds since the mission start; window_close null = no deadline.
# Run: task_server --ros-args -p mission_file:=constrained.yaml -p wait_weight:=0.5 \
#        -p lateness_weight:=1.0 -p dwell_weight:=0.2
world_size: 4.0
agents:
  - {name: robot1, x: 0.5, y: 0.5, speed: 1.48, capabilities: [camera]}
  - {name: robot2, x: 3.5, y: 0.5, speed: 1.48, capabilities: []}
tasks:
  # Inspect: only an agent with a camera may do it, and it must stay 1.5 s within 0.2 m.
  - name: inspect_valve
    x: 1.0
    y: 3.0
    radius: 0.2
    dwell: 1.5
    coupling: {required_capability: camera}
  # Deliver: the window opens 2 s into the mission and closes at 20 s; robot2 is preferred,
  # any other agent pays 0.5 extra.
  - name: deliver_parts
    x: 3.0
    y: 2.5
    window_open: 2.0
    window_close: 20.0
    priority: 2.0
    coupling: {preferred: [robot2], preference_cost: 0.5}
  # Patrol point: anyone but robot1 (forbidden: infinite cost), 0.5 s of dwell, no deadline.
  - name: patrol_gate
    x: 2.0
    y: 0.8
    dwell: 0.5
    window_close: null
    coupling: {forbidden: [robot1]}
