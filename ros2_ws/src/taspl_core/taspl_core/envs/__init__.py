"""The tasks the benchmarks learn in: Gymnasium classics with their §5-2 variants, the robot
tasks that plugins add, and the per-task run settings. Imports only `method`."""
