"""Weakly compressible SPH subdomain solver (Wendland, Tait, delta-SPH, DBC/mDBC).

2D, arrays shaped (N, dim). One concept per module:

* :mod:`sph.particles` ParticleSet (idp lifelong, ptype FLUID / BOUNDARY / BUFFER, pos, vel, rho, p, mass)
* :mod:`sph.geometry` lattice fills, tanks with boundary-particle walls and bed (+ mDBC ghost nodes)
* :mod:`sph.kernels` Wendland C2 and cubic spline, support 2h, h = coefh sqrt(2) dp
* :mod:`sph.eos` Tait equation of state
* :mod:`sph.neighbours` cell-linked list, particles sorted by cell, adaptive skin 0.02-0.1 x 2h
* :mod:`sph.physics` continuity, density diffusion, pressure gradient, viscosity, gravity (NumPy, pairwise)
* :mod:`sph.interaction` the fused numba gather loop and its NumPy twin
* :mod:`sph.integrators` Verlet and symplectic, :mod:`sph.timestep` variable dt
* :mod:`sph.boundaries` DBC, mDBC; :mod:`sph.damping`; :mod:`sph.gauges`; :mod:`sph.guards`
* :mod:`sph.model` SPHModel
"""
