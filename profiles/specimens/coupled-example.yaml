# A coupled (full 6×6) specimen: a round steel bar clamped in the base grip, its other end held
# by the platform grip, modelled as an Euler–Bernoulli cantilever whose tip moves with the
# platform in all six DOFs. ASSUMPTIONS: the tip (upper grip face) is at the platform reference
# point P, grips are rigid, shear deformation is neglected (Timoshenko would make x/y about 8 %
# softer at this L/d = 5).
#   d = 20 mm, free length L = 100 mm, E = 200 GPa, G = 79.3 GPa
#   A = πd²/4 = 3.142e-4 m²,  I = πd⁴/64 = 7.854e-9 m⁴,  J = 2I
#   kz  = EA/L       = 6.283e8 N/m        krz = GJ/L    = 1.246e4 N·m/rad
#   kx  = ky = 12EI/L³ = 1.885e7 N/m      krx = kry = 4EI/L = 6.283e4 N·m/rad
#   bending–shear coupling 6EI/L² = 9.425e5 N (= N·m/m):
#     x with ry:  the tip slope dx/dz = +ry, so K[x][ry] = K[ry][x] = −6EI/L²
#     y with rx:  the tip slope dy/dz = −rx, so K[y][rx] = K[rx][y] = +6EI/L²
# Positive definite: kx·kry − (6EI/L²)² = (48 − 36)(EI)²/L⁴ > 0.
name: coupled-example
description: 20 mm steel bar, 100 mm free length, cantilever stiffness with bending–shear coupling
material: steel (E = 200 GPa, G = 79.3 GPa)
geometry:
  diameter_m: 0.020
  free_length_m: 0.100
stiffness:
  #   x         y        z        rx       ry        rz
  - [ 1.885e7,  0.0,     0.0,     0.0,    -9.425e5,  0.0    ]  # Fx   N/m, N/rad
  - [ 0.0,      1.885e7, 0.0,     9.425e5, 0.0,      0.0    ]  # Fy
  - [ 0.0,      0.0,     6.283e8, 0.0,     0.0,      0.0    ]  # Fz
  - [ 0.0,      9.425e5, 0.0,     6.283e4, 0.0,      0.0    ]  # Mx   N·m/m, N·m/rad
  - [-9.425e5,  0.0,     0.0,     0.0,     6.283e4,  0.0    ]  # My
  - [ 0.0,      0.0,     0.0,     0.0,     0.0,      1.246e4]  # Mz
damping_s: 2.0e-5   # assumption: stiffness-proportional, as paper-steel.yaml
