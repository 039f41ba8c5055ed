# A smooth (unnotched, Kt = 1) round 7075-T6 aluminium fatigue specimen (d = 8 mm, 25 mm gauge length) whose axial (z)
# response follows the cyclic law of engine/fatigue (Masing loops, rainflow–Miner damage from the
# strain–life curve with the Smith–Watson–Topper mean-stress parameter, softening, fracture).
#
# SOURCES (constants in SI units below):
# - N. E. Dowling, "Mechanical Behavior of Materials", 4th ed., Pearson 2013, Table 14.1,
#   7075-T6 aluminium: E = 71 GPa, σ'f = 1466 MPa, b = −0.143, ε'f = 0.262, c = −0.619,
#   H' (K') = 977 MPa, n' = 0.106. Values as commonly quoted from that table; verify them against
#   the printed table before any design use.
# - σu = 572 MPa: typical handbook value for 7075-T6 bar (APPROXIMATE; only used by Goodman).
# - No endurance limit: aluminium alloys have none (fatigue strengths are quoted at 5·10^8
#   cycles); every counted cycle above the reversal gate does damage.
#
# MODEL CHOICES:
# - cyclic_curve: fitted. The table's constants are far from compatible (b/c = 0.231 against the
#   fitted n' = 0.106), and the fitted curve gives the realistic, flatter loops. Consequence: a
#   force-controlled test does NOT follow Basquin σa = σ'f (2N)^b exactly — at a given stress the
#   fitted curve has less plastic strain than the strain–life curve implies, so lives from the
#   strain–life model are longer than Basquin's (see tests/engine/test_fatigue_specimen.py).
# - SWT is the mean-stress parameter Dowling recommends for aluminium alloys.
name: smooth-aluminium-7075
description: 7075-T6 aluminium round bar, d 8 mm, L 25 mm; axial LCF/HCF fatigue law
material: 7075-T6 aluminium (Dowling Table 14.1)
geometry:
  gauge_length_m: 0.025
  diameter_m: 0.008
# kz = E·A/L = 71e9 · π·0.008²/4 / 0.025 = 1.428e8 N/m (checked by the loader within 2 %)
#          kx     ky     kz       krx    kry    krz
stiffness: [1.0e8, 1.0e8, 1.428e8, 1.0e4, 1.0e4, 1.0e4]   # N/m ×3, N·m/rad ×3 (nominal)
damping_s: 2.0e-5   # assumption, as paper-steel.yaml
fatigue:
  axis: z
  life_model: strain-life
  mean_stress: swt
  material:
    name: 7075-T6 aluminium
    youngs_modulus_pa: 71.0e9
    fatigue_strength_coefficient_pa: 1466.0e6   # σ'f
    fatigue_strength_exponent: -0.143           # b
    fatigue_ductility_coefficient: 0.262        # ε'f
    fatigue_ductility_exponent: -0.619          # c
    cyclic_curve: fitted
    cyclic_strength_coefficient_pa: 977.0e6     # H' (K')
    cyclic_hardening_exponent: 0.106            # n'
    ultimate_strength_pa: 572.0e6               # approximate
    endurance_limit_pa: null
    sources:
      - "Dowling, Mechanical Behavior of Materials, 4th ed. (2013), Table 14.1: 7075-T6"
      - "ultimate strength: typical handbook value for 7075-T6 (approximate)"
  softening:
    onset_damage: 0.9
    loss_at_failure: 0.5
    exponent: 2.0
