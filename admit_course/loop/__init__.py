"""The closed loop: the runner that wires the blocks (measure, observe, reference, admittance, control, step) and the metrics of a run."""
