#pragma once
/// @file
/// The paper's printed numbers: the one place where they are kept. Everything else in the
/// report is computed; these are only the reference values put beside the computed ones.

#include <array>
#include <string>
#include <vector>

#include "model/structure.hpp"
#include "stability/table1.hpp"

namespace rths::report {

/// How a printed statement is checked against our number.
enum class ClaimKind {
  kEquals,      ///< the printed value, to its printed precision: |ours - value| <= half a unit of the last printed digit
  kLessThan,    ///< "less than value": ours < value
  kMoreThan,    ///< "more than value": ours > value
  kHolds,       ///< a yes/no statement: agreement when our check holds (value unused)
};

/// One numeric statement of the paper.
struct PaperClaim {
  std::string id;         ///< stable key, e.g. "s61_mass_nominal_20hz"
  std::string section;    ///< where it is printed: "3.2", "Eq. 15", "Table 1", ...
  std::string statement;  ///< the statement, paraphrased closely (plain text)
  ClaimKind kind = ClaimKind::kEquals;
  double value = 0.0;     ///< the printed number (ratios as fractions, frequencies in Hz, delays in s)
  /// The printed precision: the unit of the last printed digit (0.01 for "0.15", 1e-6 for 3.844e-3).
  double resolution = 0.0;
  std::string printed;    ///< the number as printed, for the table
};

/// Every numeric statement of Sections 3.2, 4.1, 4.3, 5.2, 6.1 and 6.2 and Eqs. 13, 15, 17, 18, 20.
const std::vector<PaperClaim>& PaperClaims();
/// The claim with this id; throws std::invalid_argument for an unknown id.
const PaperClaim& FindPaperClaim(const std::string& id);

/// One row of Table 1: unstable probability [%] at p_ku, the three quartiles and p_kn.
using PaperTable1Row = stability::Table1ReferenceRow;
/// Table 1 as printed (20 natural frequencies, 1..20 Hz).
const std::vector<PaperTable1Row>& PaperTable1();
/// True for the set-up of the paper's Table 1: Eq. 12's actuator, a +-10 % box, the stiffness
/// term, xi = 0.02 and no compensator. Only then is the printed table a reference for ours.
bool IsPaperTable1Setup(const std::array<double, 4>& servo, double relative_half_width, model::SpecimenTerm term,
                        double damping_ratio, bool compensated);

}  // namespace rths::report
