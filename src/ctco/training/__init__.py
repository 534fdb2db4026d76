"""Training an agent on a task: the loop in task time (`loop`), evaluation, callbacks, the run
folder and its logs (`run_log`), and the real-time runner (`realtime`). Imports agents, envs and
core; nothing below imports it."""
