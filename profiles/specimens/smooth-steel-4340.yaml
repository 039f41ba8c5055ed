# A smooth (unnotched, Kt = 1) round AISI 4340 fatigue specimen (d = 8 mm, 50 mm gauge length) whose axial (z) response
# follows the cyclic law of engine/fatigue: Masing loops on the Ramberg–Osgood curve, Miner damage
# per rainflow cycle from the strain–life curve (modified Morrow mean stress), stiffness falling
# from D = 0.9 and fracture at D = 1. The other DOFs are linear elastic as in paper-steel.yaml.
#
# SOURCES (constants in SI units below):
# - Strain–life and cyclic constants: N. E. Dowling, "Mechanical Behavior of Materials", 4th ed.,
#   Pearson 2013, Table 14.1, AISI 4340 steel, aircraft quality, 409 HB, σu = 1468 MPa:
#   σ'f = 1879 MPa, b = −0.0859, ε'f = 0.640, c = −0.636, H' (K') = 1910 MPa, n' = 0.123.
#   E = 207 GPa is the usual handbook value for low-alloy steel (APPROXIMATE: check the table's
#   modulus column of your edition). These are values as commonly quoted from that table;
#   verify them against the printed table before any design use.
# - The endurance limit is NOT from the table: it is Basquin's amplitude at 10^6 cycles,
#   σ'f (2·10^6)^b = 540 MPa (an assumption; the 0.5·σu rule of thumb would give ~700 MPa).
#
# MODEL CHOICES:
# - cyclic_curve: compatible uses n' = b/c = 0.135 and K' = σ'f/ε'f^(b/c) = 1996 MPa instead of
#   the fitted 0.123 / 1910 MPa, so that the strain–life and stress–life curves describe the same
#   stable loops: a force-controlled test then follows Basquin and a strain-controlled test
#   Coffin–Manson. With the fitted pair the two predictions of one force-controlled test differ by
#   up to ~30 % in life at 10^4–10^5 cycles.
# - No cyclic hardening/softening transient: the stable curve applies from the first cycle.
name: smooth-steel-4340
description: AISI 4340 (aircraft quality) round bar, d 8 mm, L 50 mm; axial LCF/HCF fatigue law
material: AISI 4340 steel, 409 HB (Dowling Table 14.1)
geometry:
  gauge_length_m: 0.050
  diameter_m: 0.008
# kz = E·A/L = 207e9 · π·0.008²/4 / 0.050 = 2.081e8 N/m (checked by the loader within 2 %)
#          kx     ky     kz       krx    kry    krz
stiffness: [2.0e8, 2.0e8, 2.081e8, 2.0e4, 2.0e4, 2.0e4]   # N/m ×3, N·m/rad ×3
damping_s: 2.0e-5   # assumption, as paper-steel.yaml
fatigue:
  axis: z
  life_model: strain-life
  mean_stress: manson-halford   # modified Morrow: σ'f − σm in both terms (Dowling eq. 14.16)
  material:
    name: AISI 4340 (aircraft quality, 409 HB)
    youngs_modulus_pa: 207.0e9
    fatigue_strength_coefficient_pa: 1879.0e6   # σ'f
    fatigue_strength_exponent: -0.0859          # b
    fatigue_ductility_coefficient: 0.640        # ε'f
    fatigue_ductility_exponent: -0.636          # c
    cyclic_curve: compatible
    cyclic_strength_coefficient_pa: 1910.0e6    # H' (K') fitted, kept for cyclic_curve: fitted
    cyclic_hardening_exponent: 0.123            # n' fitted
    ultimate_strength_pa: 1468.0e6
    endurance_limit_pa: 540.0e6                 # assumption: Basquin at 10^6 cycles
    sources:
      - "Dowling, Mechanical Behavior of Materials, 4th ed. (2013), Table 14.1: AISI 4340 aircraft quality"
      - "endurance limit: Basquin amplitude at 1e6 cycles (assumption)"
  softening:
    onset_damage: 0.9      # stiffness starts to fall at D = 0.9 (assumption)
    loss_at_failure: 0.5   # and has lost 50 % at D = 1, where the section cracks
    exponent: 2.0
