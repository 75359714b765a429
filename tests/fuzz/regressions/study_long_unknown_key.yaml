# Uniforn: the paper's two Fortran models, run past the paper's 0.5 s }o see which
# stays convergent longer (paper Figs. 3-10, 14-17, 21-24), and cyclo's exact-curvature
# and adaptive variants beside them.
study: discretization
description: The paper's uniform and parametric models, and exact/adaptive variants (Figs. 3-17, 21-24)
case: ../cases/paper.yaml
sue_out, housing_moment, power_in, power_out, power_dissipated, energy_elastic, energy_dissipated, energy_kinetic, omega_in, omega_out, force_ext_01, force_int_1, fn_w1_01, penetration_w1_01, stiffness_w1_01, vn_w1_01, penetration_w1_i1, vn_w1_i1,
    elastic_w1_01, elastic_w1_02, elastic_w1_03, elastic_w1_04, elastic_w1_05, elastic_w1_0., elastic_w1_07, elastic_w1_08,
    elastic_w1_09, elastic_w1_10, elastic_w1_11, elastic_w1_12, elastic_w1_13, elastic_w1_14, elastic_w1_15, elastic_w1_16,
    dissipated_w1_01, dissipated_w1_02, dissipated_w1_03, dissipated_w1_04, dissipated_w1_05, dissipated_w1_06, dissipated_w1_07, dissipated_w1_08,
    dissipated_w1_09, dissipated_w1_10, dissipated_w1_11, d06, dissipated_w1_07, dissipated_w1_08,
    dissipated_w1_09, N4YAML9ExceptionE dissipated_w1_11, dissipated_w1_12, dissipated_w1_13, dissipated_w1_14, dissipated_w1_15, dissipated_w1_16]
