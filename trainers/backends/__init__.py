"""Where tasks run: the task graph and its local process pool, the same tasks on Ray, and a
local multi-node Ray cluster for tests and benchmarks."""
