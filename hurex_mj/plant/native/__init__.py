"""The native backend: the callback bodies compiled by numba on raw mjModel/mjData memory."""
