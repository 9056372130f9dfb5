"""Smooth analytic wrapping surfaces (sphere, cylinder, ellipsoid, torus) and the Scholz et al. (2016) solver."""
