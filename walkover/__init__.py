"""walkover: stable walkover gaits for the walking acrobot via the virtual constraint generator."""

import casadi as _ca

try:  # keep casadi 3.7 numpy behaviour (results follow the input type) without the notice
    _ca.GlobalOptions.setNumpyMode(-1)
except AttributeError:
    pass

__version__ = "0.1.0"
