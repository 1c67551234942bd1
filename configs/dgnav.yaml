# DGNav: dynamic edge fusion E_geo + omega_1 E_sem + omega_2 E_inst (gamma is fixed in training).
name: dgnav
planner: {preset: dgnav}
