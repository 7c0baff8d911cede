"""The seed's applications, built on the generic toolbox: one package per robot capability.

* :mod:`~fishocp.applications.bcd` -- the buoyancy control device: minimum-time depth
  change (Sec. 5.2.3), tracking by NMPC and PDA (Sec. 5.2.4), stability analysis (Sec. 5.2.2);
* :mod:`~fishocp.applications.steering` -- heading control of the planar fish over
  unreliable links (Ch. 4), calibration (Sec. 2.5) and identification (Sec. 3.4);
* :mod:`~fishocp.applications.fish3d` -- manoeuvres of the 3-D fish (Sec. 5.1);
* :mod:`~fishocp.applications.tomography` -- motion tomography of flow fields (Ch. 6).

Importing this package registers their problem kinds and backends.
"""
from . import bcd, fish3d, steering, tomography

__all__ = ["bcd", "fish3d", "steering", "tomography"]
