# The specimen of Wang, Fan & Chen (2014), §5.1 "Fixed stiffness simulation".
#
# The paper gives: "the axial stiffness along z direction is 2.0e5 N/mm, and the shear stiffness
# and the torsional stiffness are defined as 2.0e7 N·mm/rad".
#   axial z:   2.0e5 N/mm     = 2.0e8 N/m
#   2.0e7 N·mm/rad            = 2.0e4 N·m/rad
# OUR READING (the paper is ambiguous): the second value carries rotational units, so it is the
# stiffness of all three rotations — bending about x and y and torsion about z. The paper gives
# no translational shear value, so x and y take the axial value 2.0e8 N/m. The paper's values
# are "factitiously settled", not derived from a real bar, so no geometry is given.
name: paper-steel
description: Paper §5.1 fixed-stiffness specimen (diagonal, our reading of the shear value)
material: steel (nominal, linear elastic)
#          kx     ky     kz     krx    kry    krz
stiffness: [2.0e8, 2.0e8, 2.0e8, 2.0e4, 2.0e4, 2.0e4]   # N/m ×3, N·m/rad ×3
# Assumption (not in the paper): stiffness-proportional damping D = β K, β = 20 µs, about 2 %
# of critical at the ~2 kHz platform-on-specimen mode of the default machine.
damping_s: 2.0e-5
