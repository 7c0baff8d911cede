"""Linear time-invariant design: the model wrapper, pole placement / LQR / Kalman, certificates, trigger bounds."""
