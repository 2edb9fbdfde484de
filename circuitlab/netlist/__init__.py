"""The netlist data model: immutable elements and circuits, SPICE reading and writing.

This package knows nothing of analyses; analyses read a :class:`FlatCircuit`
and call each element's ``stamp`` with a stamper of their own.
"""
