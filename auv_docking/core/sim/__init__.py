"""The simulators: the continuous loop, simulate(), the numba batch kernel, campaigns."""
