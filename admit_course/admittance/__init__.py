"""The admittance block: eq. (19) bends q_d around the estimated external torque into q_r, and the guard that keeps q_r inside the joint range."""
