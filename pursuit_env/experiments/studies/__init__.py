"""Studies: estimator accuracy, self-calibration, the boundary layer and Theorem 2, each writing a doc."""
