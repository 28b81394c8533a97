"""The operator's side of the block diagram: Kinect skeleton -> geometry-vector angles (eqs. 1-3) -> Baxter's desired trajectory q_d."""
