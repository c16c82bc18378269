"""Does physics agree with the theory? Metrics and pass/fail checks of a run against its gait, and the
disturbance experiments of Fig. 10."""
