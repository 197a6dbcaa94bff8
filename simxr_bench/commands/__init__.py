"""Click commands of simxr-bench, registered in simxr_bench.cli."""
