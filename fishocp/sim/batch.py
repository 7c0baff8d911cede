"""Many runs of one model in one call (Monte Carlo), Sec. 3.4.

Two engines evaluate the same step Function of
:func:`fishocp.sim.integrators.step_function`:

* ``"numpy"`` (default for the fixed-step methods): the Function's SX algorithm
  translated to numpy (:func:`fishocp.sim.vectorize.numpy_function`), one array
  element per run, one Python call per time step;
* ``"casadi"``: the step accumulated over time (``mapaccum``) and mapped over runs
  (``map``), evaluated by CasADi's virtual machine in a single call (the only
  engine for CVODES).

Both give the same numbers (tested to round-off).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_choice, require_int
from fishocp.models.base import Model

from .integrators import Method, Simulation, check_inputs, step_function
from .vectorize import numpy_function

__all__ = ["simulate_batch"]


def simulate_batch(model: Model, x0: ArrayLike, inputs: ArrayLike, dt: float,
                   method: Method | str = Method.RK2, substeps: int = 1, threads: int = 1,
                   engine: str | None = None) -> Simulation:
    """Simulate ``n_runs`` runs at once.

    Parameters
    ----------
    model
        The model.
    x0
        Initial states, shape ``(n_runs, nx)``.
    inputs
        Inputs held over each sample, shape ``(n_runs, n_steps, nu)``.
    dt, method, substeps
        As in :func:`~fishocp.sim.integrators.step_function`.
    threads
        ``>1`` evaluates the CasADi map with thread parallelisation.
    engine
        ``"numpy"`` or ``"casadi"``; default numpy for RK2/RK4, casadi for CVODES.

    Returns
    -------
    Simulation
        ``x`` of shape ``(n_runs, n_steps + 1, nx)``.
    """
    x0, inputs = check_inputs(model, x0, inputs, batched=True)
    require_int('threads', threads, minimum=1)
    runs, n, nu = inputs.shape
    step = step_function(model, dt, method, substeps)  # validates method, dt, substeps
    method = Method(method)
    if engine is None:
        engine = "casadi" if method is Method.CVODES else "numpy"
    require_choice("engine", engine, ("numpy", "casadi"))
    if engine == "numpy":
        if method is Method.CVODES:
            raise ProblemError("`engine` 'numpy' needs a fixed-step `method` (rk2 or rk4), not cvodes")
        g = numpy_function(step)
        x = np.empty((runs, n + 1, model.nx))
        x[:, 0] = x0
        state = x0.T.copy()
        for k in range(n):
            state = g(state, inputs[:, k, :].T)[0]
            x[:, k + 1] = state.T
        return Simulation(t=dt * np.arange(n + 1), x=x, u=inputs)
    run = step.mapaccum(n)
    mapped = run.map(runs, "thread", threads) if threads > 1 else run.map(runs)
    # map over runs: x0 columns per run, inputs as blocks of n columns per run
    u_blocks = inputs.transpose(2, 0, 1).reshape(nu, runs * n)
    out = np.asarray(mapped(x0.T, u_blocks))  # (nx, runs * n)
    traj = out.reshape(model.nx, runs, n).transpose(1, 2, 0)
    x = np.concatenate([x0[:, None, :], traj], axis=1)
    return Simulation(t=dt * np.arange(n + 1), x=x, u=inputs)
