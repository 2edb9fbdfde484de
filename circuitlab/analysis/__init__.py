"""Numeric analyses, one module each; every analysis returns a frozen result object."""
