"""Task server: mission model, cost model, task progress, shared QoS and the task_server node."""
