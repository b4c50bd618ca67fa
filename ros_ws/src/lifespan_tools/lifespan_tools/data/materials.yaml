# Materials for the tool library. SI units; Basquin: N = basquin_a * (stress range, Pa) ** -basquin_b.
#
# ASA (3D-printed by FFF, e.g. ApolloX), as the paper's tools. The paper takes its values
# from Brcic et al. (2021); that source was not available to us, so these are representative
# values for FFF ASA, stated as assumptions:
# - youngs_modulus_pa 2.0e9, poissons_ratio 0.35: typical data-sheet values for ASA
#   filament printed flat (1.8-2.2 GPa, 0.33-0.37).
# - density_kg_m3 1070: ApolloX / ASA data sheets (1.05-1.07 g/cm3).
# - basquin_b 8.0 and basquin_a 1e62: an S-N line through N = 1e6 cycles at a 10 MPa stress
#   range, with a slope of 1/8 in log-log, in the range reported for FFF thermoplastics
#   (exponents 6-12). Under it a 20 MPa range lasts 3.9e3 cycles and 30 MPa 152 cycles.
# - ultimate_strength_pa 4.0e7: tensile strength of printed ASA (35-45 MPa), used only by
#   the optional Goodman mean-stress correction.
# - endurance_limit_pa: none (0): the optional endurance limit is off unless a caller sets it.
asa:
  youngs_modulus_pa: 2.0e9
  poissons_ratio: 0.35
  density_kg_m3: 1070
  basquin_a: 1e62
  basquin_b: 8.0
  ultimate_strength_pa: 4.0e7
