"""The 3-D bonded-sphere model (Cundall & Strack 1979; Potyondy & Cundall 2004, as PFC3D): its kernels.

The state travels as namedtuples of flat arrays (``groups``), advanced by
:func:`dem.spheres.step.run_steps` in an explicit ordered pipeline:
neighbours (``neighbours``) -> contact and bond laws (``laws``) -> walls and
platens (``walls``) -> integration with local damping (``motion``) -> platen
control -> recorders. ``assembly`` holds the arrays of one model and calls the
kernels; ``timestep`` bounds the critical step; ``lattices`` builds regular
packings. The user guide is ``docs/dem3d.md``. The 2-D model (``dem.kernels``)
is independent of this package.
"""
