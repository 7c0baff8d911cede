"""Reproduce the seed's figures and tables: one registry, a runner and a report (``fishocp reproduce``).

* :data:`~fishocp.reproduce.registry.ITEMS`: every reproduced figure, table and equation,
  with the seed's values, tolerances, expected verdicts and explanations;
* :func:`~fishocp.reproduce.runner.run`: compute and judge them (``quick=True``: short
  horizons, few Monte Carlo runs);
* :func:`~fishocp.reproduce.report.write`: ``index.html``, ``report.md`` and ``results.json``
  with the figures as PNG.

>>> from fishocp.reproduce import ITEMS, run, select
>>> report = run(select(ITEMS, ["eq_3_31"]), quick=True)
>>> report.results[0].verdict.value, report.ok
('reproduced', True)
"""
from .registry import ITEMS, by_id
from .report import write
from .runner import ItemResult, QuantityResult, RunReport, run, select
from .spec import Call, Check, Item, ProblemFile, Quantity, Verdict

__all__ = ["ITEMS", "by_id", "run", "select", "write", "RunReport", "ItemResult", "QuantityResult", "Item",
           "Quantity", "Check", "Verdict", "ProblemFile", "Call"]
