"""Sensorless estimation of the external torque: the generalized-momentum observers (eqs. 5-18), the corrections a
practitioner applies to their estimate, and the other observers of the field compared with them by the observer
benchmark (second-order residual, Kalman filter, disturbance observer, super-twisting observer; their scores)."""
