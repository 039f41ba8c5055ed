# The paper's softening specimen (section 5.2) five times softer: the adaptive controller must
# hold the case-5.2 figures on it without retuning (issue #2). Falls to 10 % between 0.7 and 0.8 s.
name: paper-softening-5x-softer
description: Paper §5.2 specimen ×0.2, softening to 10 % between 0.7 s and 0.8 s
material: steel (nominal; stands in for crack growth or yield)
stiffness: [4.0e+07, 4.0e+07, 4.0e+07, 4.0e+03, 4.0e+03, 4.0e+03]   # N/m ×3, N·m/rad ×3
damping_s: 2.0e-5   # assumption, as paper-steel.yaml; D follows K(t) down
schedule:
  - {start_s: 0.7, end_s: 0.8, factor: 0.1}
