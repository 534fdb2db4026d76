"""The method's conventions, free of tasks and learners: time in seconds (`timing`), RBF options
(`options`), a decision and the `Policy` protocol (`decision`), configurations (`config`), random
streams, observation layouts, the checkpoint file format (`npz_files`) and small helpers.
Imports nothing else of ctco."""
