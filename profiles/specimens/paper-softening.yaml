# Wang, Fan & Chen (2014), §5.2 "Variable stiffness simulation": "The stiffness of the specimen
# alters online to 10% of the original value between 0.7 s and 0.8 s of the simulation time",
# i.e. from 2.0e5 N/mm (2.0e7 N·mm/rad) to 2.0e4 N/mm (2.0e6 N·mm/rad), Figure 14.
# Base stiffness and its reading as in paper-steel.yaml: the rotational 2.0e4 N·m/rad applies to
# bending rx, ry and torsion rz; x and y take the axial 2.0e8 N/m (the paper gives no value).
# The paper does not say how the stiffness changes inside the window; we ramp linearly, the
# whole 6×6 matrix together (t is test time from the start of the run).
name: paper-softening
description: Paper §5.2 specimen softening to 10 % between 0.7 s and 0.8 s
material: steel (nominal; stands in for crack growth or yield)
#          kx     ky     kz     krx    kry    krz
stiffness: [2.0e8, 2.0e8, 2.0e8, 2.0e4, 2.0e4, 2.0e4]   # N/m ×3, N·m/rad ×3
damping_s: 2.0e-5   # assumption, as paper-steel.yaml; D follows K(t) down
schedule:
  - {start_s: 0.7, end_s: 0.8, factor: 0.1}
