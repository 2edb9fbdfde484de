"""Tolerance analysis: Monte Carlo as an array axis, worst case, sensitivities and yield."""
