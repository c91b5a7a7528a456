#pragma once
/// @file
/// Grey-box identification: the named parameters of a loop file's actuator (its expression, with
/// its delay or delay formula) fitted to a frequency-response estimate, the others held at their
/// nominal values.
///
/// Parameters with a positive nominal are fitted in ln(value / nominal) (so they stay positive),
/// others in (value - nominal) / max(|nominal|, 1). The model compared with the estimate is the
/// sampled response of G(s) e^{-s tau} through the hold, as the structure fits have it
/// (model_structure.hpp: exact under a zero-order hold, else the hold's first aliases folded); Levenberg-Marquardt from the nominal values (and from every
/// parameter at half and at twice its nominal), weighted by the estimate's standard error.
/// Intervals: 95 % from cov = kappa s^2 (J^T J)^{-1}. `stable` says whether the fitted actuator's
/// poles all lie in the open left half-plane.

#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "identification/frequency_fit.hpp"
#include "identification/measured_data.hpp"
#include "identification/model_structure.hpp"
#include "model/loop_description.hpp"

namespace rths::identification {

/// The fit of a loop file's parameters.
struct GreyBoxFit {
  std::vector<std::string> names;       ///< the fitted parameters, as asked
  std::vector<StructureParameter> parameters;  ///< each fitted parameter: value, std, 95 % interval
  model::ParameterValues values;        ///< the fitted values (only the fitted names)
  lti::TransferFunction actuator;       ///< the actuator's rational part at the fitted values
  double delay_s = 0.0;                 ///< its transport delay there [s]
  bool fitted = false;
  bool stable = false;
  double chi_square = std::numeric_limits<double>::infinity();
  double scale = std::numeric_limits<double>::quiet_NaN();
  double fit_rms_db = std::numeric_limits<double>::quiet_NaN(), fit_rms_deg = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;
  std::string domain = "frequency";  ///< frequency | time
  double time_nrmse = std::numeric_limits<double>::quiet_NaN();  ///< the time-domain fit's output error / RMS of the measured
  std::string message;
};

/// Fits `names` of `loop`'s parameters to the band. Throws std::invalid_argument for an unknown
/// or repeated name, an empty list, an MDOF loop or a loop whose actuator does not depend on a
/// named parameter (naming it); a fit that finds no finite optimum is returned not fitted.
GreyBoxFit FitLoopParameters(const FitBand& band, const model::LoopDescription& loop, const std::vector<std::string>& names,
                             const FrequencyFitOptions& options = {});

/// The same parameters fitted in the time domain: output error y - y_model over the record after
/// `options.transient_samples` (y_model the command filtered by the sampled response, at rest
/// before the record, as FitStructureTime), Levenberg-Marquardt from the three starts screened on
/// the first max(8192, 8 transient) samples and the best refined on all; intervals from
/// cov = s^2 (J^T J)^{-1} inflated by the residual's correlation. `band_min_hz`/`band_max_hz`
/// receive the command's excited band (CommandBand at `options.band_fraction`). Throws as
/// FitLoopParameters, and std::invalid_argument for a constant command.
GreyBoxFit FitLoopParametersTime(const MeasuredData& data, const model::LoopDescription& loop,
                                 const std::vector<std::string>& names, const TimeStructureOptions& options,
                                 double& band_min_hz, double& band_max_hz);

/// The sampled response of the fitted actuator (see the file comment).
std::complex<double> GreyBoxSampledResponse(const GreyBoxFit& fit, const FitBand& band, double omega_rad_s);

/// The prediction of `command` (at rest before it) by the fitted actuator as the time-domain fit
/// simulates it: under a zero-order hold exactly (every alias), else with the hold's first aliases.
std::vector<double> SimulateGreyBox(const GreyBoxFit& fit, const FitBand& hold, const std::vector<double>& command,
                                    double sample_rate_hz);

/// The loop file `loop_text` (the file the grey box started from) with each fitted parameter
/// replaced by `{ nominal = value, range = its 95 % interval }` (a header comment says so; toml++
/// writes the tables, so the file's own comments are not kept).
std::string FormatGreyBoxLoopFile(const std::string& loop_text, const GreyBoxFit& fit, const std::string& record_source,
                                  const std::string& loop_source);

}  // namespace rths::identification
