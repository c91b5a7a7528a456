#include "uncertainty/weight_fit.hpp"
#include "lti/constants.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <fmt/format.h>

namespace rths::uncertainty {

namespace {

using lti::kTwoPi;
constexpr double kNepersToDb = 20.0 / 2.302585092994046;
/// The constraints ask for log|W| - log r >= kCoverageMargin (1e-6 nepers, 1e-5 dB) rather than >= 0,
/// so that Ipopt's own feasibility tolerance (tol = 1e-9) and bound relaxation cannot leave an
/// active constraint a hair below coverage; the cost in gap is negligible.
constexpr double kCoverageMargin = 1e-6;
/// Bounds on the log pole/zero frequencies, as factors beyond the coverage range: a pole or zero
/// further out has no effect inside the range except through the gain, so bounding them keeps the
/// problem compact without changing its optimum.
constexpr double kRootRangeFactor = 1e3;

std::vector<double> LogGrid(double lo_hz, double hi_hz, int points_per_decade) {
  const double decades = std::log10(hi_hz / lo_hz);
  const int n = std::max(2, static_cast<int>(std::ceil(decades * points_per_decade)) + 1);
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) w[i] = kTwoPi * lo_hz * std::pow(10.0, decades * i / (n - 1));
  return w;
}

// log r on a grid. An envelope that is not finite and > 0 somewhere cannot be fitted: no weight of
// finite gain covers an unbounded perturbation (a box that holds a plant with a pole on the
// imaginary axis), so that is an error, never a weight that covers the rest.
double LogEnvelopeAt(const EnvelopeFunction& envelope, double omega) {
  const double r = envelope(omega);
  if (!(std::isfinite(r) && r > 0.0))
    throw std::invalid_argument(fmt::format(
        "weight fit: the envelope to cover is {:g} at {:.6g} Hz; it must be finite and > 0 at every frequency (an unbounded "
        "envelope: a plant of the box may have a pole on the imaginary axis, and no weight of finite gain covers it)",
        r, omega / kTwoPi));
  return std::log(r);
}

std::vector<double> LogEnvelope(const EnvelopeFunction& envelope, const std::vector<double>& omega) {
  std::vector<double> out(omega.size());
  for (std::size_t i = 0; i < omega.size(); ++i) out[i] = LogEnvelopeAt(envelope, omega[i]);
  return out;
}

EnvelopeFunction VertexEnvelopeOf(const model::ParameterBox& box) {
  return [&box](double w) { return VertexEnvelope(box, w).value; };
}

void RequireBand(double lo, double hi, const std::string& what) {
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo > 0.0 && hi > lo))
    throw std::invalid_argument(fmt::format("{} = [{:g}, {:g}] Hz: must satisfy 0 < low < high", what, lo, hi));
}

void RequireBox(const model::ParameterBox& box) {
  const double d = box.relative_half_width();
  if (!(d > 0.0 && d < 1.0))
    throw std::invalid_argument(fmt::format("uncertainty (box relative half-width) = {:g}: must be in (0, 1)", d));
  box.nominal().RequireStable("nominal servo model of the weight fit");
}

/// 0.5 log(w^2 + e^{2u}) without overflow, with w given as log w.
double HalfLogSum(double log_w, double u) {
  const double m = std::max(log_w, u);
  return m + 0.5 * std::log1p(std::exp(-2.0 * std::abs(log_w - u)));
}

/// e^{2u} / (w^2 + e^{2u}) = 1 / (1 + e^{2(log w - u)}), stably.
double Fraction(double log_w, double u) {
  const double t = 2.0 * (log_w - u);
  if (t > 0.0) {
    const double e = std::exp(-t);
    return e / (1.0 + e);
  }
  return 1.0 / (1.0 + std::exp(t));
}

/// The TNLP adaptor: every number comes from detail::FitProblem.
class FitTnlp : public Ipopt::TNLP {
 public:
  FitTnlp(const detail::FitProblem& problem, std::vector<double> start, double lower, double upper)
      : problem_(problem), x_(std::move(start)), lower_(lower), upper_(upper) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = problem_.variables();
    m = static_cast<Ipopt::Index>(problem_.constraint_omega.size());
    nnz_jac_g = n * m;
    nnz_h_lag = n;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    x_l[0] = -1e19;
    x_u[0] = 1e19;
    for (Ipopt::Index i = 1; i < n; ++i) {
      x_l[i] = lower_;
      x_u[i] = upper_;
    }
    for (Ipopt::Index i = 0; i < m; ++i) {
      g_l[i] = kCoverageMargin;
      g_u[i] = 1e19;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    if (init_x)
      for (Ipopt::Index i = 0; i < n; ++i) x[i] = x_[i];
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = problem_.Objective(Vec(n, x));
    return std::isfinite(f);
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    const auto g = problem_.ObjectiveGradient(Vec(n, x));
    std::copy(g.begin(), g.end(), grad);
    return true;
  }
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    const auto c = problem_.Constraints(Vec(n, x));
    std::copy(c.begin(), c.end(), g);
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* rows,
                  Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      for (Ipopt::Index i = 0; i < m; ++i)
        for (Ipopt::Index j = 0; j < n; ++j) {
          rows[i * n + j] = i;
          cols[i * n + j] = j;
        }
      return true;
    }
    const auto jac = problem_.ConstraintJacobian(Vec(n, x));
    std::copy(jac.begin(), jac.end(), values);
    return true;
  }
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index m,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    if (values == nullptr) {
      for (Ipopt::Index j = 0; j < n; ++j) rows[j] = cols[j] = j;
      return true;
    }
    const auto h = problem_.LagrangianHessianDiagonal(Vec(n, x), sigma, std::vector<double>(lambda, lambda + m));
    std::copy(h.begin(), h.end(), values);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x_.assign(x, x + n);
  }
  const std::vector<double>& x() const { return x_; }

 private:
  static std::vector<double> Vec(Ipopt::Index n, const Ipopt::Number* x) { return std::vector<double>(x, x + n); }
  const detail::FitProblem& problem_;
  std::vector<double> x_;
  double lower_, upper_;
};

std::string IpoptStatusName(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "Unknown_Status";
}

struct SolveResult {
  std::vector<double> x;
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  int iterations = 0;
};

SolveResult SolveWithIpopt(const detail::FitProblem& problem, const std::vector<double>& start, double lower,
                           double upper, const WeightFitOptions& options) {
  // The sequential MUMPS behind Ipopt keeps global state: one solve at a time in the process.
  static std::mutex ipopt_mutex;
  const std::lock_guard<std::mutex> lock(ipopt_mutex);
  SolveResult result;
  result.x = start;
  try {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    auto opts = app->Options();
    opts->SetIntegerValue("print_level", 0);
    opts->SetStringValue("sb", "yes");
    opts->SetStringValue("print_user_options", "no");
    opts->SetIntegerValue("max_iter", options.max_iterations);
    opts->SetNumericValue("tol", options.tolerance);
    opts->SetStringValue("hessian_approximation", options.exact_hessian ? "exact" : "limited-memory");
    opts->SetStringValue("mu_strategy", "adaptive");
    if (app->Initialize() != Ipopt::Solve_Succeeded) return result;
    auto* raw = new FitTnlp(problem, start, lower, upper);
    Ipopt::SmartPtr<Ipopt::TNLP> tnlp = raw;
    result.status = app->OptimizeTNLP(tnlp);
    if (IsValid(app->Statistics())) result.iterations = app->Statistics()->IterationCount();
    result.x = raw->x();
  } catch (...) {
    result.status = Ipopt::NonIpopt_Exception_Thrown;
  }
  return result;
}

/// The weight of x: W(s) = k prod (s + z_i) / (s + p_i).
lti::TransferFunction ToTransferFunction(const std::vector<double>& x, int order) {
  std::vector<std::complex<double>> zeros, poles;
  for (int i = 0; i < order; ++i) {
    zeros.emplace_back(-std::exp(x[1 + i]), 0.0);
    poles.emplace_back(-std::exp(x[1 + order + i]), 0.0);
  }
  return lti::TransferFunction(lti::Polynomial::FromRoots(zeros) * std::exp(x[0]), lti::Polynomial::FromRoots(poles));
}

/// A local maximum of a function of frequency, refined off the grid.
struct Peak {
  double omega = 0.0;
  double value = -std::numeric_limits<double>::infinity();
};

/// Grid points whose value is within this many nepers of the grid maximum (or above `floor`) are
/// refined: between grid points a function can rise above its grid samples only by its curvature
/// times the squared half-spacing, far less than this.
constexpr double kRefineWindow = 1e-2;
/// Golden-section iterations on [w_{i-1}, w_{i+1}] in log frequency: 0.618^40 ~ 4e-9 of a grid step.
constexpr int kGoldenIterations = 40;

/// The local maxima of f on `grid` (values given) that lie within kRefineWindow of the grid
/// maximum or above `floor`, each refined by golden-section search between its grid neighbours.
/// This is what turns a grid check into a certificate: the value between grid points is bounded by
/// the refined maxima, not just sampled.
template <class F>
std::vector<Peak> RefinedPeaks(const std::vector<double>& grid, const std::vector<double>& values, F&& f, double floor) {
  double top = -std::numeric_limits<double>::infinity();
  for (double v : values) top = std::max(top, v);
  std::vector<Peak> peaks;
  const std::size_t n = grid.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double prev = i > 0 ? values[i - 1] : -std::numeric_limits<double>::infinity();
    const double next = i + 1 < n ? values[i + 1] : -std::numeric_limits<double>::infinity();
    if (!(values[i] >= prev && values[i] >= next)) continue;
    if (values[i] < top - kRefineWindow && values[i] < floor) continue;
    Peak best{grid[i], values[i]};
    double a = std::log(grid[i > 0 ? i - 1 : i]), b = std::log(grid[i + 1 < n ? i + 1 : i]);
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - g * (b - a), d = a + g * (b - a);
    double fc = f(std::exp(c)), fd = f(std::exp(d));
    for (int k = 0; k < kGoldenIterations && b > a; ++k) {
      if (fc > fd) {
        b = d;
        d = c;
        fd = fc;
        c = b - g * (b - a);
        fc = f(std::exp(c));
      } else {
        a = c;
        c = d;
        fc = fd;
        d = a + g * (b - a);
        fd = f(std::exp(d));
      }
    }
    if (fc > best.value) best = {std::exp(c), fc};
    if (fd > best.value) best = {std::exp(d), fd};
    peaks.push_back(best);
  }
  return peaks;
}

/// The violations log r - log|W| of x over the certification grid, refined off the grid.
std::vector<Peak> ViolationPeaks(const std::vector<double>& x, const EnvelopeFunction& envelope,
                                 const std::vector<double>& omega, const std::vector<double>& log_r, double floor) {
  std::vector<double> v(omega.size());
  for (std::size_t i = 0; i < omega.size(); ++i) v[i] = log_r[i] - detail::LogMagnitude(x, omega[i]);
  return RefinedPeaks(omega, v,
                      [&](double w) { return LogEnvelopeAt(envelope, w) - detail::LogMagnitude(x, w); },
                      floor);
}

double WorstOf(const std::vector<Peak>& peaks) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const auto& p : peaks) worst = std::max(worst, p.value);
  return worst;
}

/// Largest violation log r - log|W| on a grid (no refinement; used for the start).
double GridViolation(const std::vector<double>& x, const std::vector<double>& omega, const std::vector<double>& log_r) {
  double worst = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < omega.size(); ++i) worst = std::max(worst, log_r[i] - detail::LogMagnitude(x, omega[i]));
  return worst;
}

bool AllFinite(const std::vector<double>& x) {
  return std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); });
}

}  // namespace

std::string to_string(WeightFitStatus status) {
  switch (status) {
    case WeightFitStatus::kSolved: return "solved";
    case WeightFitStatus::kGainRaised: return "gain_raised";
    case WeightFitStatus::kIterationLimit: return "iteration_limit";
    case WeightFitStatus::kSolverFailure: return "solver_failure";
  }
  return "unknown";
}

void WeightFitOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    throw std::invalid_argument(fmt::format("WeightFitOptions::{} = {:g} must be {}", field, value, rule));
  };
  if (order < 1 || order > 4) fail("order", order, "in 1..4");
  RequireBand(band_low_hz, band_high_hz, "WeightFitOptions band [band_low_hz, band_high_hz]");
  RequireBand(coverage_low_hz, coverage_high_hz, "WeightFitOptions coverage [coverage_low_hz, coverage_high_hz]");
  if (band_points_per_decade < 2) fail("band_points_per_decade", band_points_per_decade, ">= 2");
  if (constraint_points_per_decade < 2) fail("constraint_points_per_decade", constraint_points_per_decade, ">= 2");
  if (certification_factor < 1) fail("certification_factor", certification_factor, ">= 1");
  if (max_tightening_rounds < 0) fail("max_tightening_rounds", max_tightening_rounds, ">= 0");
  if (max_iterations < 1) fail("max_iterations", max_iterations, ">= 1");
  if (!(tolerance > 0.0)) fail("tolerance", tolerance, "> 0");
  if (initial_zeros_rad_s.size() != initial_poles_rad_s.size() ||
      (!initial_zeros_rad_s.empty() && static_cast<int>(initial_zeros_rad_s.size()) != order))
    fail("initial_zeros_rad_s.size()", static_cast<double>(initial_zeros_rad_s.size()),
         "0 or the order, and equal to initial_poles_rad_s.size()");
  for (const auto* v : {&initial_zeros_rad_s, &initial_poles_rad_s})
    for (double r : *v)
      if (!(std::isfinite(r) && r > 0.0)) fail("initial zero/pole", r, "finite and > 0 [rad/s]");
}

WeightFigures EvaluateWeight(const Weight& weight, const model::ParameterBox& box, double band_low_hz,
                             double band_high_hz, double coverage_low_hz, double coverage_high_hz,
                             int band_points_per_decade, int coverage_points_per_decade) {
  const double d = box.relative_half_width();
  if (!(d > 0.0 && d < 1.0))
    throw std::invalid_argument(fmt::format("uncertainty (box relative half-width) = {:g}: must be in (0, 1)", d));
  return EvaluateWeight(weight, VertexEnvelopeOf(box), band_low_hz, band_high_hz, coverage_low_hz, coverage_high_hz, band_points_per_decade,
                        coverage_points_per_decade);
}

WeightFigures EvaluateWeight(const Weight& weight, const EnvelopeFunction& envelope, double band_low_hz, double band_high_hz,
                             double coverage_low_hz, double coverage_high_hz, int band_points_per_decade, int coverage_points_per_decade) {
  RequireBand(band_low_hz, band_high_hz, "band");
  RequireBand(coverage_low_hz, coverage_high_hz, "coverage range");
  if (band_points_per_decade < 2 || coverage_points_per_decade < 2)
    throw std::invalid_argument("EvaluateWeight: points per decade must be >= 2");
  WeightFigures fig;
  const auto band = LogGrid(band_low_hz, band_high_hz, band_points_per_decade);
  double sum = 0.0;
  for (double w : band) sum += std::log(weight.Magnitude(w) / envelope(w));
  fig.mean_gap_db = kNepersToDb * sum / static_cast<double>(band.size());
  fig.band_points = static_cast<int>(band.size());
  const auto cover = LogGrid(coverage_low_hz, coverage_high_hz, coverage_points_per_decade);
  fig.coverage_points = static_cast<int>(cover.size());
  // A NaN ratio (an envelope or weight that cannot be evaluated there) counts as not covered.
  auto log_ratio = [&](double w) {
    const double v = std::log(envelope(w) / weight.Magnitude(w));
    return std::isnan(v) ? std::numeric_limits<double>::infinity() : v;
  };
  std::vector<double> values(cover.size());
  for (std::size_t i = 0; i < cover.size(); ++i) values[i] = log_ratio(cover[i]);
  double worst = -std::numeric_limits<double>::infinity();
  for (const auto& p : RefinedPeaks(cover, values, log_ratio, std::numeric_limits<double>::infinity())) {
    if (p.value > worst) {
      worst = p.value;
      fig.worst_frequency_hz = p.omega / kTwoPi;
    }
  }
  fig.max_coverage_ratio = std::exp(worst);
  return fig;
}

Weight WeightFitSummary::weight() const { return Weight(fmt::format("fitted:{}", order), transfer_function); }

std::vector<double> WeightFitSummary::NumeratorDescending() const { return transfer_function.num().Descending(); }
std::vector<double> WeightFitSummary::DenominatorDescending() const { return transfer_function.den().Descending(); }

std::string WeightFitSummary::BriefReport() const {
  return fmt::format("fitted:{} {}: mean gap {:.3f} dB over {:g}-{:g} Hz, max r/|W| {:.6f} ({}), {} iterations, {:.3f} s",
                     order, to_string(status), figures.mean_gap_db, band_low_hz, band_high_hz,
                     figures.max_coverage_ratio, certified ? "certified" : "NOT certified", iterations, solve_time_s);
}

std::string WeightFitSummary::FullReport() const {
  std::ostringstream out;
  out << BriefReport() << "\n";
  out << "  W(s) = " << fmt::format("{:.6g}", gain);
  for (int i = 0; i < order; ++i) out << fmt::format(" (s + {:.6g})/(s + {:.6g})", zeros_rad_s[i], poles_rad_s[i]);
  out << "\n";
  out << fmt::format("  Ipopt {} in {} solve(s), {} constraints; coverage {:g}-{:g} Hz certified on {} points, worst at {:.6g} Hz\n",
                     ipopt_status, solves, constraint_points, coverage_low_hz, coverage_high_hz,
                     figures.coverage_points, figures.worst_frequency_hz);
  if (!message.empty()) out << "  " << message << "\n";
  return out.str();
}

WeightFitSummary FitWeight(const model::ParameterBox& box, const WeightFitOptions& options) {
  options.Validate();
  RequireBox(box);
  return FitWeight(VertexEnvelopeOf(box), options);
}

WeightFitSummary FitWeight(const EnvelopeFunction& envelope, const WeightFitOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  options.Validate();
  const int n = options.order;

  detail::FitProblem problem;
  problem.order = n;
  problem.band_omega = LogGrid(options.band_low_hz, options.band_high_hz, options.band_points_per_decade);
  problem.band_log_r = LogEnvelope(envelope, problem.band_omega);
  problem.constraint_omega = LogGrid(options.coverage_low_hz, options.coverage_high_hz, options.constraint_points_per_decade);
  problem.constraint_log_r = LogEnvelope(envelope, problem.constraint_omega);
  const auto cert_omega = LogGrid(options.coverage_low_hz, options.coverage_high_hz,
                                  options.constraint_points_per_decade * options.certification_factor);
  const auto cert_log_r = LogEnvelope(envelope, cert_omega);
  const double lower = std::log(kTwoPi * options.coverage_low_hz / kRootRangeFactor);
  const double upper = std::log(kTwoPi * options.coverage_high_hz * kRootRangeFactor);

  // Start: zeros spread log-uniformly over the band, each pole a band-fraction above its zero,
  // so that W rises across the band as r does.
  std::vector<double> x(2 * n + 1, 0.0);
  const double lo = std::log(kTwoPi * options.band_low_hz), hi = std::log(kTwoPi * options.band_high_hz);
  const double step = (hi - lo) / n;
  for (int i = 0; i < n; ++i) {
    x[1 + i] = options.initial_zeros_rad_s.empty() ? lo + step * i : std::log(options.initial_zeros_rad_s[i]);
    x[1 + n + i] = options.initial_poles_rad_s.empty() ? lo + step * (i + 1) : std::log(options.initial_poles_rad_s[i]);
  }
  for (int i = 1; i <= 2 * n; ++i) x[i] = std::clamp(x[i], lower, upper);
  x[0] = 0.0;
  if (options.feasible_start)
    x[0] = GridViolation(x, problem.constraint_omega, problem.constraint_log_r) + 2.0 * kCoverageMargin;

  // The best certified weight so far: a candidate is certified by raising its gain by its worst
  // violation on the certification grid (W scales uniformly with k).
  std::vector<double> best;
  double best_objective = std::numeric_limits<double>::infinity();
  auto certify = [&](std::vector<double> candidate) {
    const double v = WorstOf(ViolationPeaks(candidate, envelope, cert_omega, cert_log_r, 0.0));
    if (v > -kCoverageMargin) candidate[0] += v + 2.0 * kCoverageMargin;
    return candidate;
  };
  auto consider = [&](const std::vector<double>& candidate) {
    if (!AllFinite(candidate)) return;
    const auto c = certify(candidate);
    const double f = problem.Objective(c);
    if (f < best_objective) {
      best_objective = f;
      best = c;
    }
  };
  consider(x);

  WeightFitSummary s;
  s.order = n;
  s.band_low_hz = options.band_low_hz;
  s.band_high_hz = options.band_high_hz;
  s.coverage_low_hz = options.coverage_low_hz;
  s.coverage_high_hz = options.coverage_high_hz;
  s.status = WeightFitStatus::kGainRaised;
  bool done = false;
  for (int round = 0; round <= options.max_tightening_rounds && !done; ++round) {
    const SolveResult r = SolveWithIpopt(problem, x, lower, upper, options);
    ++s.solves;
    s.iterations += r.iterations;
    s.ipopt_status = IpoptStatusName(r.status);
    s.constraint_points = static_cast<int>(problem.constraint_omega.size());
    const bool converged = r.status == Ipopt::Solve_Succeeded || r.status == Ipopt::Solved_To_Acceptable_Level;
    if (!converged) {
      consider(r.x);
      s.status = r.status == Ipopt::Maximum_Iterations_Exceeded ? WeightFitStatus::kIterationLimit
                                                                : WeightFitStatus::kSolverFailure;
      s.message = fmt::format("Ipopt returned {} in solve {}; the best certified weight so far is returned",
                              s.ipopt_status, s.solves);
      done = true;
      break;
    }
    x = r.x;
    const auto peaks = ViolationPeaks(x, envelope, cert_omega, cert_log_r, -kCoverageMargin);
    if (WorstOf(peaks) <= 0.0) {
      // Certified as solved: no gain adjustment needed.
      best = x;
      best_objective = problem.Objective(x);
      s.status = WeightFitStatus::kSolved;
      done = true;
      break;
    }
    consider(x);
    // Tighten: every refined local maximum of the violation that comes near zero becomes a constraint.
    for (const auto& p : peaks) {
      if (p.value > -kCoverageMargin) {
        problem.constraint_omega.push_back(p.omega);
        problem.constraint_log_r.push_back(LogEnvelopeAt(envelope, p.omega));
      }
    }
  }
  if (s.status == WeightFitStatus::kGainRaised)
    s.message = fmt::format("coverage not certified after {} tightening round(s); the gain was raised to certify it",
                            options.max_tightening_rounds);

  if (best.empty()) throw std::runtime_error("weight fit: no candidate weight with finite parameters was found");
  s.gain = std::exp(best[0]);
  for (int i = 0; i < n; ++i) {
    s.zeros_rad_s.push_back(std::exp(best[1 + i]));
    s.poles_rad_s.push_back(std::exp(best[1 + n + i]));
  }
  s.transfer_function = ToTransferFunction(best, n);
  const int cert_ppd = options.constraint_points_per_decade * options.certification_factor;
  s.figures = EvaluateWeight(s.weight(), envelope, options.band_low_hz, options.band_high_hz, options.coverage_low_hz,
                             options.coverage_high_hz, cert_ppd, cert_ppd);
  s.certified = s.figures.max_coverage_ratio <= 1.0;
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::vector<WeightFitSummary> FitWeights(const model::ParameterBox& box, const std::vector<int>& orders,
                                         const WeightFitOptions& options, const FitProgress& progress) {
  RequireBox(box);
  return FitWeights(VertexEnvelopeOf(box), orders, options, progress);
}

std::vector<WeightFitSummary> FitWeights(const EnvelopeFunction& envelope, const std::vector<int>& orders,
                                         const WeightFitOptions& options, const FitProgress& progress) {
  std::vector<WeightFitSummary> out;
  for (std::size_t k = 0; k < orders.size(); ++k) {
    WeightFitOptions o = options;
    o.order = orders[k];
    if (k > 0 && orders[k] <= orders[k - 1])
      throw std::invalid_argument(fmt::format("FitWeights: orders must increase, got {} after {}", orders[k], orders[k - 1]));
    WeightFitSummary fit = FitWeight(envelope, o);
    if (k > 0 && out.back().certified) {
      // The previous optimum, padded with cancelling pairs at the band's geometric centre.
      const auto& prev = out.back();
      o.initial_zeros_rad_s = prev.zeros_rad_s;
      o.initial_poles_rad_s = prev.poles_rad_s;
      const double centre = kTwoPi * std::sqrt(o.band_low_hz * o.band_high_hz);
      for (int i = prev.order; i < o.order; ++i) {
        o.initial_zeros_rad_s.push_back(centre);
        o.initial_poles_rad_s.push_back(centre);
      }
      WeightFitSummary warm = FitWeight(envelope, o);
      if (warm.certified && (!fit.certified || warm.figures.mean_gap_db < fit.figures.mean_gap_db)) {
        warm.solve_time_s += fit.solve_time_s;
        warm.iterations += fit.iterations;
        warm.solves += fit.solves;
        warm.message = (warm.message.empty() ? "" : warm.message + "; ") +
                       fmt::format("started from the order-{} fit (better than the default start's {:.3f} dB)",
                                   prev.order, fit.figures.mean_gap_db);
        fit = warm;
      } else {
        fit.solve_time_s += warm.solve_time_s;
        fit.iterations += warm.iterations;
        fit.solves += warm.solves;
      }
    }
    out.push_back(fit);
    if (progress) progress(out.size(), orders.size());
  }
  return out;
}

namespace detail {

double LogMagnitude(const std::vector<double>& x, double omega) {
  const int n = static_cast<int>(x.size() - 1) / 2;
  const double lw = std::log(omega);
  double out = x[0];
  for (int i = 0; i < n; ++i) out += HalfLogSum(lw, x[1 + i]) - HalfLogSum(lw, x[1 + n + i]);
  return out;
}

std::vector<double> LogMagnitudeGradient(const std::vector<double>& x, double omega) {
  const int n = static_cast<int>(x.size() - 1) / 2;
  const double lw = std::log(omega);
  std::vector<double> g(x.size());
  g[0] = 1.0;
  for (int i = 0; i < n; ++i) {
    g[1 + i] = Fraction(lw, x[1 + i]);
    g[1 + n + i] = -Fraction(lw, x[1 + n + i]);
  }
  return g;
}

std::vector<double> LogMagnitudeHessianDiagonal(const std::vector<double>& x, double omega) {
  const int n = static_cast<int>(x.size() - 1) / 2;
  const double lw = std::log(omega);
  std::vector<double> h(x.size(), 0.0);
  for (int i = 0; i < n; ++i) {
    const double a = Fraction(lw, x[1 + i]), b = Fraction(lw, x[1 + n + i]);
    h[1 + i] = 2.0 * a * (1.0 - a);
    h[1 + n + i] = -2.0 * b * (1.0 - b);
  }
  return h;
}

double FitProblem::Objective(const std::vector<double>& x) const {
  double sum = 0.0;
  for (std::size_t j = 0; j < band_omega.size(); ++j) sum += LogMagnitude(x, band_omega[j]) - band_log_r[j];
  return sum / static_cast<double>(band_omega.size());
}

std::vector<double> FitProblem::ObjectiveGradient(const std::vector<double>& x) const {
  std::vector<double> g(x.size(), 0.0);
  for (double w : band_omega) {
    const auto gj = LogMagnitudeGradient(x, w);
    for (std::size_t k = 0; k < g.size(); ++k) g[k] += gj[k];
  }
  for (double& v : g) v /= static_cast<double>(band_omega.size());
  return g;
}

std::vector<double> FitProblem::Constraints(const std::vector<double>& x) const {
  std::vector<double> c(constraint_omega.size());
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = LogMagnitude(x, constraint_omega[i]) - constraint_log_r[i];
  return c;
}

std::vector<double> FitProblem::ConstraintJacobian(const std::vector<double>& x) const {
  const std::size_t nv = x.size();
  std::vector<double> jac(constraint_omega.size() * nv);
  for (std::size_t i = 0; i < constraint_omega.size(); ++i) {
    const auto gi = LogMagnitudeGradient(x, constraint_omega[i]);
    std::copy(gi.begin(), gi.end(), jac.begin() + static_cast<std::ptrdiff_t>(i * nv));
  }
  return jac;
}

std::vector<double> FitProblem::LagrangianHessianDiagonal(const std::vector<double>& x, double sigma,
                                                          const std::vector<double>& lambda) const {
  std::vector<double> h(x.size(), 0.0);
  const double wf = sigma / static_cast<double>(band_omega.size());
  for (double w : band_omega) {
    const auto hj = LogMagnitudeHessianDiagonal(x, w);
    for (std::size_t k = 0; k < h.size(); ++k) h[k] += wf * hj[k];
  }
  for (std::size_t i = 0; i < constraint_omega.size(); ++i) {
    const auto hi = LogMagnitudeHessianDiagonal(x, constraint_omega[i]);
    for (std::size_t k = 0; k < h.size(); ++k) h[k] += lambda[i] * hi[k];
  }
  return h;
}

}  // namespace detail

}  // namespace rths::uncertainty
