# The towed vehicle of Table 1 (Cochran et al. 1992), SI units.
# Derivatives per rad; rate derivatives nondimensionalised with c/(2V).
mass_kg: 30.91
length_m: 1.76
ref_area_m2: 0.0324
ref_length_m: 0.203
x_cr_m: 0.889
inertia_kg_m2: [1.2558, 10.563, 10.563]
CL_alpha: 51.57
Cm_alpha: -70.69
Cm_q: -1173.87
CL_de: 5.66        # read as C_L_delta_e: the only reading that reproduces Eqs. (18a, 18b) (NOTES.md)
Cm_de: 37.48       # read as C_m_delta_e
Cl_p: -160.61
Cl_da: 15.2
# --- not in Table 1: ASSUMPTIONS (see docs/physics.md) ---
CY_beta: -51.57    # ASSUMPTION pitch/yaw symmetry (I_y = I_z, yaw SCAS mirrors pitch): -CL_alpha
Cn_beta: 70.69     # ASSUMPTION symmetry: -Cm_alpha
Cn_r: -1173.87     # ASSUMPTION symmetry: Cm_q
CY_dr: 5.66        # ASSUMPTION symmetry, + rudder = nose-right moment (mirror of elevator): +CL_de
Cn_dr: 37.48       # ASSUMPTION symmetry: +Cm_de
Cl_beta: 0.0       # ASSUMPTION cruciform body, no dihedral effect
CD0: 0.40          # ASSUMPTION axial force coefficient on S = 0.0324 m^2 (about 80 N at 100 m/s)
induced_drag_k: 0.02   # ASSUMPTION nonlinear model only
CN_max: 2.0        # ASSUMPTION nonlinear model only: normal/side force coefficient saturation
aero_model: linear
# --- ZERO in the model (ASSUMPTION: not in Table 1, not in the paper's text; the model has no
# term for them; list = tow_sim.core.config.ZERO_DERIVATIVES, docs/physics.md 'Assumptions'):
#   rate/unsteady: CL_q, CL_alphadot, Cm_alphadot, CY_p, CY_r, CY_betadot, Cn_betadot, Cn_p, Cl_r,
#                  Cl_q, Cm_p, Cm_r
#   cross-axis:    Cl_alpha, Cm_beta, Cn_alpha, CX_alpha, CX_beta (linear model; the nonlinear
#                  option's induced drag is the only alpha/beta dependence of CX)
#   cross-control: Cl_dr, Cl_de, Cn_da, Cm_da, CY_da, CL_da, Cn_de, Cm_dr, CY_de, CL_dr
