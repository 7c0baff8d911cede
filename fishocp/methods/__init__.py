"""How problems are solved: numerical methods that know no application.

``nlp`` (CasADi's NLP solvers and their status tables), ``qp`` (OSQP set up once,
updated and warm-started), ``transcription``, ``refinement`` and ``flow`` (direct
multiple shooting and switching-time refinement), ``min_time`` (the numerical
minimum-time backends), ``jerk_profiles`` (closed-form jerk-limited profiles),
``moesp`` (subspace identification), ``lti`` (gain synthesis and certificates),
``least_squares`` and ``least_squares_kkt`` (the backends of :class:`fishocp.LeastSquares` and its KKT check).
Modules are imported on use; importing this package imports none of them.
"""
