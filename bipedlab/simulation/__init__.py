"""Simulating the hybrid walker: result types, inputs, and the two engines that compute the same walk.

* :mod:`~bipedlab.simulation.status`: the integer codes with which both engines say how a walk ended;
* :mod:`~bipedlab.simulation.results`: :class:`Step`, :class:`Solution`, :class:`StopReason`, and the
  engines' common raw result :class:`EngineRun` with its conversion to a Solution;
* :mod:`~bipedlab.simulation.inputs`: :class:`Push` (and the push torque J^T F both engines add),
  :class:`SampledControl` (and the noise generator), the state's coordinate names;
* :mod:`~bipedlab.simulation.reference_engine`: the reference engine, ``scipy.integrate.solve_ivp``;
* :mod:`~bipedlab.simulation.compiled_engine`: the numba engine, a replica of the reference in machine code;
* :mod:`~bipedlab.simulation.hybrid`: :func:`simulate` (checks the inputs, picks the engine) and the course's
  default walk;
* :mod:`~bipedlab.simulation.batch`: :func:`simulate_many`, many walks on a pool of threads.

:func:`bipedlab.simulation.hybrid.simulate` chooses between the engines; both read the model parameters
(``BipedParams.as_array()``), the rules (:class:`bipedlab.three_link.rules.HybridRules`) and the
controller's law as data, so there is nothing to keep in sync between them.
"""
