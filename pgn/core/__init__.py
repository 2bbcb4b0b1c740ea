"""The primitives every layer uses: the Statistics and Direction records, the curvature
safeguard and solves, the seed plan, the errors a run reports."""
