"""Reports: figures (Bode with −3 dB points and specification limits, families of
responses, op-amp open-loop gain against each stage's noise gain, Vout(F) of the
FSR bridge, histograms, transient envelopes) and the self-contained HTML report.

* :mod:`circuitlab.figures` draws on :class:`matplotlib.figure.Figure`
  objects directly (no pyplot state, any backend) and encodes them as PNG/SVG.
* :mod:`circuitlab.report.html` assembles the HTML page (figures embedded as
  base64 PNG, every text escaped).
* :mod:`circuitlab.report.build` runs the analyses of a design and writes the
  report folder: ``build_report(design, output_dir)``; the command line is
  ``circuitlab report DESIGN -o DIR``.
"""
