# paper-steel.yaml with every stiffness × 0.2: a controller tuned for the paper specimen meets a
# softer one (e.g. an aluminium or polymer-insert specimen). Reading of the paper's values as in
# paper-steel.yaml.
name: paper-steel-5x-softer
description: Paper §5.1 specimen, all stiffnesses × 0.2
material: nominal (softer than the paper specimen)
#          kx     ky     kz     krx    kry    krz
stiffness: [4.0e7, 4.0e7, 4.0e7, 4.0e3, 4.0e3, 4.0e3]   # N/m ×3, N·m/rad ×3
damping_s: 2.0e-5   # assumption, as paper-steel.yaml (D = β K scales with K)
