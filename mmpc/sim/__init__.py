"""Closed-loop simulation: integrators, plants, the closed loop, recordings."""
