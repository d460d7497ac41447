"""The pure model of the slider-crank drive (no ROS): PM synchronous motor, inverter, mechanism,
their integration, the drive's protection and the step schedule.

Used by the plant simulator (sc_plant), by the controllers as their nominal model (sc_controller)
and by the single-process reference loop (sc_system). The functions that run at every step are
compiled with numba (:mod:`sc_model.kernel`); with ``NUMBA_DISABLE_JIT=1`` the same source runs
interpreted, with bit-identical results.
"""
