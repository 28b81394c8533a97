"""Sample submission: this module kills its process on import (the others are correct)."""
import os

os._exit(3)


def momentum_input(tau, C, qd, G):
    return tau
