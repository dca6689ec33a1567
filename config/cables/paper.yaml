# Tow cable of Sec. IV, SI units (NOTES.md).
diameter_m: 0.0072847              # 0.0239 ft
mass_per_length_kg_per_m: 0.059527 # 0.04 lb/ft weight / g
drag_model: paper_mach             # C_c = 1.17 + M_n/40 - M_n^2/4 + 5 M_n^3/8; pi C_f piecewise in M_p
length_m: 50.0
n_segments: 10
drag_lumping: paper                # Eqs. (4), (10): segment j's drag with the velocity of m_j, all on m_j (docs/physics.md, 'Lumping')
