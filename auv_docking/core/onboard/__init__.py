"""The onboard runtime: the discrete controller step and the checks around it."""
