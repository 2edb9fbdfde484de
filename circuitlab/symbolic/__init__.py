"""Symbolic linear analysis: MNA over polynomial rings, transfer functions, sections, sensitivities.

Modules (imports flow downwards only):

- :mod:`~circuitlab.symbolic.determinant` -- bounded memoized Laplace expansion of sparse
  polynomial matrices (``det`` and Cramer ratios).
- :mod:`~circuitlab.symbolic.mna` -- element stamps over ``ZZ[s, symbols...]``.
- :mod:`~circuitlab.symbolic.sections` -- first/second-order sections, ``w0``, ``zeta``, ``Q``,
  poles and zeros.
- :mod:`~circuitlab.symbolic.transfer` -- :func:`~circuitlab.symbolic.transfer.transfer_function`
  and its frozen result.
- :mod:`~circuitlab.symbolic.sensitivity` -- normalized sensitivities ``S_x^y = (x/y) dy/dx``.

Symbols are named after designators; subcircuit internals ``X1.R2`` become ``X1_R2`` and a
library op-amp ``X1`` brings ``A0_X1`` and ``GBW_X1``.  Names are Python identifiers (other
characters become ``_``); two elements whose names coincide are an error naming both.  Parse
the text of a result with its names bound (``E``, ``I``, ``re``... are sympy names)::

    sympy.parse_expr(text, local_dict={n: sympy.Symbol(n) for n in result.symbol_names})

Nothing is imported here, so ``import circuitlab.symbolic`` stays cheap.
"""
