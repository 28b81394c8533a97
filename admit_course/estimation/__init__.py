"""Sensorless estimation of the external torque: the generalized-momentum observers (eqs. 5-18) and the corrections a practitioner applies to their estimate."""
