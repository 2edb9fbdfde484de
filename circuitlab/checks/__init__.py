"""Design-rule checks: one rule per module, a common :class:`Finding` type, a runner.

>>> from circuitlab.design import load_design
>>> from circuitlab.checks import run_checks
>>> report = run_checks(load_design("designs/accelerometer_rc"))   # doctest: +SKIP
>>> [f.severity for f in report.by_id("anti-alias")]               # doctest: +SKIP
['fail']
"""

from circuitlab.checks.finding import SEVERITIES, Finding, worst_severity
from circuitlab.checks.run import CHECKS, CheckReport, run_checks

__all__ = ["Finding", "SEVERITIES", "worst_severity", "CheckReport", "run_checks", "CHECKS"]
