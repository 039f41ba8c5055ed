# paper-steel.yaml with every stiffness × 5: a controller tuned for the paper specimen meets a
# stiffer one (the paper's motivation in §5.2: "the specimen is replaced by another specimen of
# different material"). Reading of the paper's values as in paper-steel.yaml.
name: paper-steel-5x-stiffer
description: Paper §5.1 specimen, all stiffnesses × 5
material: nominal (stiffer than the paper specimen)
#          kx     ky     kz     krx    kry    krz
stiffness: [1.0e9, 1.0e9, 1.0e9, 1.0e5, 1.0e5, 1.0e5]   # N/m ×3, N·m/rad ×3
damping_s: 2.0e-5   # assumption, as paper-steel.yaml (D = β K scales with K)
