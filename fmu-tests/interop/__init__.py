"""Helpers of the interop tests (fmu-tests/test_interop_*.py).

* :mod:`interop.loops` -- the settings of ``fmpy_master.run_closed_loop`` that
  reproduce the conventions of FMPy's SSP master and of libcosim, and the
  conversions of those tools' results into the record format of
  ``fmpy_master.run_closed_loop`` (row k: plant outputs at t_k, controller outputs
  of the step that starts at t_k).
* :mod:`interop.tools` -- running CraneSystem.ssp in FMPy and libcosim, the
  libcosim ``connect_real_variables`` loop, and ``fmutool -check``.
* :mod:`interop.pyplant` -- building the independent pythonfmu plant
  (``interop/PyCranePlant.py``), or any pythonfmu script (``build_script``), at test time.
"""
