# Tether of the small wind-tunnel model (Sec. V, docs/stability.md).  Not in the paper: every
# value is an ASSUMPTION.
diameter_m: 0.0010                   # ASSUMPTION 1 mm braided line
mass_per_length_kg_per_m: 0.0010     # ASSUMPTION 1 g/m (braided polyester of 1 mm); 1.2-3.6 g in the air, 1-2 % of the model
drag_model: constant                 # ASSUMPTION no Mach effects below 45 m/s (M < 0.14)
crossflow_cd: 1.17                   # ASSUMPTION the paper's C_c at M_n -> 0 (Sec. IV); a cylinder at Re = V d / nu ~ 10^3 has C_d ~ 1.0-1.2
tangential_picf: 0.038               # ASSUMPTION the paper's pi C_f at M_p -> 0 (Sec. IV)
length_m: 1.2                        # ASSUMPTION default; stability-boundary sets it per case
n_segments: 5                        # Sec. V: n = 5 (vehicle + 4 tether masses)
drag_lumping: paper                  # the paper's simulation (Sec. V reuses it, n = 5): Eqs. (4), (10)
