"""Discrete operators (cotan Laplacian, mass, gradient, divergence) and the heat-method solver."""
