#include "report/paper_reference.hpp"

#include <cmath>

#include <stdexcept>

namespace rths::report {

const std::vector<PaperClaim>& PaperClaims() {
  using K = ClaimKind;
  static const std::vector<PaperClaim> kClaims = {
      // Eq. 13: the +/-10 % box of Eq. 12 (Section 3.2).
      {"eq13_a3_min", "Eq. 13", "lower bound of a3", K::kEquals, 643.1, 0.1, "643.1"},
      {"eq13_a3_max", "Eq. 13", "upper bound of a3", K::kEquals, 786.0, 0.1, "786.0"},
      {"eq13_a2_min", "Eq. 13", "lower bound of a2", K::kEquals, 3.054e5, 0.001e5, "3.054e5"},
      {"eq13_a2_max", "Eq. 13", "upper bound of a2", K::kEquals, 3.732e5, 0.001e5, "3.732e5"},
      {"eq13_a1_min", "Eq. 13", "lower bound of a1", K::kEquals, 5.822e7, 0.001e7, "5.822e7"},
      {"eq13_a1_max", "Eq. 13", "upper bound of a1", K::kEquals, 7.116e7, 0.001e7, "7.116e7"},
      {"eq13_a0_min", "Eq. 13", "lower bound of a0", K::kEquals, 5.093e9, 0.001e9, "5.093e9"},
      {"eq13_a0_max", "Eq. 13", "upper bound of a0", K::kEquals, 6.225e9, 0.001e9, "6.225e9"},
      // Eq. 15: the weight of Eq. 14 for Eq. 12.
      {"eq15_pole", "Eq. 15", "pole p of the weight W(s) [rad/s]", K::kEquals, 221.11, 0.01, "221.11"},
      {"eq15_zero_coefficient", "Eq. 15", "numerator constant 0.85/p of W(s)", K::kEquals, 3.844e-3, 0.001e-3, "3.844e-3"},
      {"s32_fig7_cover", "3.2", "the weight covers the normalised perturbations from 0.001 Hz to 100 Hz", K::kHolds, 0, 0, "covers"},
      // Section 3.2, Fig. 8: nominal stiffness margin of Eq. 12.
      {"s32_full_stiffness_below_hz", "3.2", "100 % of the stiffness can be tested when fn < 0.5 Hz", K::kHolds, 0.5, 0.1, "0.5 Hz"},
      {"s32_below_10pct_above_6hz", "3.2", "less than 10 % of the stiffness when fn > 6 Hz", K::kLessThan, 0.10, 0.01, "10 %"},
      // Section 3.2 on Table 1.
      {"s32_mc_half_at_pkn", "3.2", "about 50 % of the perturbed loops unstable at p_kn", K::kEquals, 0.50, 0.05, "approx. 50 %"},
      {"s32_mc_none_at_pku", "3.2", "none of the 10,000 loops unstable at p_ku", K::kEquals, 0.0, 0.0, "0 %"},
      {"s32_mc_first_quartile", "3.2", "less than 3 % unstable at the first quartile", K::kLessThan, 0.03, 0.01, "3 %"},
      // Section 4.1: delay and compensators.
      {"s41_delay_s", "4.1", "constant delay of Eq. 12 [s]", K::kEquals, 11.83e-3, 0.01e-3, "11.83 ms"},
      {"s41_delay_steps", "4.1", "delay in steps at 2000 Hz", K::kEquals, 24, 1, "24"},
      {"eq17_b2", "Eq. 17", "LAE numerator coefficient of z^2", K::kEquals, 317.3, 0.1, "317.3"},
      {"eq17_b1", "Eq. 17", "LAE numerator coefficient of z", K::kEquals, -608.8, 0.1, "-608.8"},
      {"eq17_b0", "Eq. 17", "LAE numerator constant", K::kEquals, 292.6, 0.1, "292.6"},
      {"eq18_b1", "Eq. 18", "IC numerator coefficient of z", K::kEquals, 25, 1, "25"},
      {"eq18_b0", "Eq. 18", "IC numerator constant", K::kEquals, -24, 1, "-24"},
      {"eq20_b2", "Eq. 20", "PLC numerator coefficient of z^2", K::kEquals, 147, 1, "147"},
      {"eq20_b1", "Eq. 20", "PLC numerator coefficient of z", K::kEquals, -142, 1, "-142"},
      {"eq20_b0", "Eq. 20", "PLC numerator constant", K::kEquals, 1, 1, "1"},
      {"eq20_a2", "Eq. 20", "PLC denominator coefficient of z^2", K::kEquals, 3, 1, "3"},
      {"eq20_a1", "Eq. 20", "PLC denominator coefficient of z", K::kEquals, 2, 1, "2"},
      {"s42_tustin_250hz", "4.2", "Tustin equivalents fit the discrete compensators below 250 Hz", K::kHolds, 250, 10, "250 Hz"},
      // Section 4.3, Fig. 10.
      {"s43_lae_nominal_full", "4.3", "nominal, LAE: 100 % of the stiffness from 0 to 20 Hz", K::kHolds, 20, 0, "0-20 Hz"},
      {"s43_ic_plc_drop_8hz", "4.3", "nominal, IC and PLC: the ratio drops significantly above 8 Hz", K::kHolds, 8, 1, "above 8 Hz"},
      {"s43_plc_better_than_ic", "4.3", "nominal: PLC slightly better than IC", K::kHolds, 0, 0, "PLC > IC"},
      {"s43_robust_full_below_1p8", "4.3", "robust: 100 % of the stiffness with all three compensators below 1.8 Hz", K::kHolds, 1.8, 0.1, "1.8 Hz"},
      {"s43_lae_robust_20hz", "4.3", "robust, LAE: more than 10 % of the stiffness at 20 Hz", K::kMoreThan, 0.10, 0.01, "10 %"},
      // Section 5.2, Fig. 13: the experimental plant of Eq. 22 at 5 Hz.
      {"s52_nominal_5hz", "5.2", "Eq. 22, fn = 5 Hz: nominal allowable stiffness ratio p_kn", K::kEquals, 0.15, 0.01, "0.15"},
      {"s52_robust_5hz", "5.2", "Eq. 22, fn = 5 Hz: robust allowable stiffness ratio p_ku", K::kEquals, 0.11, 0.01, "0.11"},
      {"s52_p020_compensated_5hz", "5.2", "Eq. 22, fn = 5 Hz: p = 0.20 below the robust margin of all three compensators", K::kHolds, 0.20, 0.01, "0.20"},
      {"s52_p020_between_15hz", "5.2", "Eq. 22, fn = 15 Hz: p = 0.20 between the robust and nominal margins, each compensator", K::kHolds, 0.20, 0.01, "0.20"},
      {"s52_sim_008_stable", "5.2", "Fig. 14: RTHS stable at p = 0.08 (fn = 5 Hz, no compensation)", K::kHolds, 0.08, 0.01, "stable"},
      {"s52_sim_014_unstable", "5.2", "Fig. 14: RTHS unstable at p = 0.14, between p_ku and p_kn (fn = 5 Hz, no compensation)", K::kHolds, 0.14, 0.01, "unstable"},
      {"s52_sim_020_unstable", "5.2", "Fig. 14: RTHS unstable at p = 0.20 (fn = 5 Hz, no compensation)", K::kHolds, 0.20, 0.01, "unstable"},
      {"s52_sim_020_comp_stable", "5.2", "Fig. 15: stable at p = 0.20, fn = 5 Hz with each compensator", K::kHolds, 0.20, 0.01, "stable"},
      {"s52_sim_15hz_comp_unstable", "5.2", "Fig. 16: unstable at p = 0.20, fn = 15 Hz with each compensator", K::kHolds, 0.20, 0.01, "unstable"},
      // Section 6.1, Figs. 17-18: mass term.
      {"s61_mass_nominal_max", "6.1", "nominal: less than 75 % of the mass can be tested", K::kLessThan, 0.75, 0.01, "75 %"},
      {"s61_mass_nominal_20hz", "6.1", "nominal: more than 63 % of the mass at 20 Hz", K::kMoreThan, 0.63, 0.01, "63 %"},
      {"s61_mass_robust_min", "6.1", "robust: more than 46 % of the mass from 0 to 20 Hz", K::kMoreThan, 0.46, 0.01, "46 %"},
      {"s61_mass_compensated_smaller", "6.1", "robust: each compensator gives a smaller mass ratio than none", K::kHolds, 0, 0, "smaller"},
      // Section 6.2, Fig. 19: damping term.
      {"s62_damping_nominal_full", "6.2", "nominal: 100 % of the damping from 0 to 20 Hz", K::kHolds, 20, 0, "0-20 Hz"},
      {"s62_damping_robust_onset", "6.2", "robust: the damping ratio starts to decrease above 16 Hz", K::kEquals, 16, 1, "16 Hz"},
      {"s62_damping_robust_20hz", "6.2", "robust: more than 76 % of the damping at 20 Hz", K::kMoreThan, 0.76, 0.01, "76 %"},
      {"s62_damping_compensated_full", "6.2", "robust, each compensator: 100 % of the damping from 0 to 20 Hz", K::kHolds, 20, 0, "0-20 Hz"},
  };
  return kClaims;
}

const PaperClaim& FindPaperClaim(const std::string& id) {
  for (const auto& c : PaperClaims())
    if (c.id == id) return c;
  throw std::invalid_argument("no paper claim with id '" + id + "'");
}

const std::vector<PaperTable1Row>& PaperTable1() {
  // Table 1 of the paper: unstable probability [%] at p_ku, p_ku + (p_kn - p_ku)/4, /2, 3/4, p_kn.
  static const std::vector<PaperTable1Row> kTable = {
      {1, {0, 2.58, 12.37, 29.07, 50.09}},  {2, {0, 2.34, 11.63, 28.87, 49.69}}, {3, {0, 1.41, 10.79, 27.98, 49.22}},
      {4, {0, 0.42, 8.74, 26.29, 50.12}},   {5, {0, 0.07, 6.95, 23.78, 48.68}},  {6, {0, 0, 4.11, 22.51, 50.29}},
      {7, {0, 0, 1.39, 18.96, 49.66}},      {8, {0, 0, 0.13, 14.11, 49.14}},     {9, {0, 0, 0, 9.04, 48.74}},
      {10, {0, 0, 0, 5.79, 47.93}},         {11, {0, 0, 0, 3.35, 46.03}},        {12, {0, 0, 0, 3.62, 42.62}},
      {13, {0, 0, 0, 5.80, 44.39}},         {14, {0, 0, 0, 9.08, 44.62}},        {15, {0, 0, 0.05, 11.95, 45.27}},
      {16, {0, 0, 0.94, 15.15, 47.44}},     {17, {0, 0, 2.61, 18.60, 46.78}},    {18, {0, 0.07, 4.38, 21.00, 46.74}},
      {19, {0, 0.12, 5.71, 22.62, 47.12}},  {20, {0, 0.40, 7.72, 24.45, 48.21}},
  };
  return kTable;
}

bool IsPaperTable1Setup(const std::array<double, 4>& servo, double relative_half_width, model::SpecimenTerm term,
                        double damping_ratio, bool compensated) {
  // The set-up is given by the same literals as the paper's (the preset, 0.10, 0.02): compare
  // them to rounding of a decimal input.
  constexpr double kSameInput = 1e-12;
  return servo == model::ServoModel::Preset("tang2018").coefficients() && std::abs(relative_half_width - 0.10) < kSameInput &&
         term == model::SpecimenTerm::kStiffness && std::abs(damping_ratio - 0.02) < kSameInput && !compensated;
}

}  // namespace rths::report
