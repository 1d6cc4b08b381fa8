"""Task server: the task board, its SQLite store and the task_server node."""
