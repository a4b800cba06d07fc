"""The embedding API: the one place that wires the language, the planner, a controller, the
simulated cell, calibration and the parameter store together."""
