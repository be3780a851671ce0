"""Analysis of recorded motions: Poincare sections, impact maps, motion labels, bifurcations.

Everything here reads recorded data only (a time series indexed by ``t`` with
``z_impact`` and ``v_impact`` columns, and an event table with ``t``, ``kind``,
``z``, ``v``), so monolithic and co-simulation results are analysed the same way.
"""

from orchestrator.analysis.motion import Motion, classify, impact_map, poincare

__all__ = ["Motion", "classify", "impact_map", "poincare"]
