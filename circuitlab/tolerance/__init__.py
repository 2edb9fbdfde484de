"""Tolerance analysis: Monte Carlo as an array axis, worst case, sensitivities and yield.

Modules (import from them directly; this package imports nothing on its own):

* :mod:`.distributions` — ``Uniform``, ``Gaussian`` (tol = k sigma), ``TruncatedGaussian``,
  ``Custom(sampler)``; ``parse_tolerance("1%")``.
* :mod:`.sampling` — ``Tolerance(pattern, distribution)``, ``SameReel``,
  ``MatchedNetwork``, ``TemperatureCoefficient``, ``ToleranceSet``,
  ``tolerances_from_mapping({"R*": "1%", "C*": "5%"})`` (the design.toml
  ``[tolerances]`` table); reproducible per-block random streams.
* :mod:`.designs` — ``design_tolerances(design)``: a design's ``[tolerances]``
  (own tolerances, reels, matched networks, temperature coefficients) as a
  ``ToleranceSet``.
* :mod:`.evaluators` — batched responses: the rational model (coefficients
  multilinear in the part values, validated against MNA) or batched MNA solves.
* :mod:`.metrics` — ``GainDb``, ``PhaseDeg``, ``PeakDb``, ``PeakFrequency``, ``F3db``,
  ``F0``, ``Zeta``, ``DcOutput``, ``DcTransfer``, ``ResponseMetric``.
* :mod:`.montecarlo` — ``monte_carlo(circuit, tolerances, metric, n=, seed=,
  chunk_size=, executor=, method=, keep_values=, limits=) -> MonteCarloResult``.
* :mod:`.worstcase` — ``sensitivities``, ``extreme_value_analysis``, ``corners``,
  ``worst_case(...) -> WorstCaseResult``.
* :mod:`.yield_` — ``yield_analysis``, ``wilson_interval``, ``YieldResult``.
* :mod:`.results_mc`, :mod:`.results_yield`, :mod:`.results_wc`, :mod:`.results_board` — the
  result objects; each exports like every result (``to_dict`` JSON-safe, ``to_csv``,
  ``to_dataframe``) and plots through :mod:`circuitlab.figures`.
* :mod:`.problem`, :mod:`.spec_limits` — ``load_problem`` (netlist or design with its merged
  tolerances) and ``resolve_limits`` / ``ToleranceProblem.limits_for`` (given limits, else the
  design's ``[spec]`` target measuring the metric, as ``circuitlab mc`` and ``wc`` judge it).

Example
-------
>>> from circuitlab.netlist.circuit import Circuit
>>> from circuitlab.tolerance.metrics import GainDb
>>> from circuitlab.tolerance.montecarlo import monte_carlo
>>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n")
>>> result = monte_carlo(rc, {"R1": "1%", "C1": "5%"}, GainDb("out", frequency=1591.55), n=10000, seed=1)
>>> result.method, result.seed
('rational', 1)
"""
