#include "simulation/virtual_rths.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "simulation/difference_equation.hpp"
#include "stability/delayed_zero_order_hold.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "lti/constants.hpp"
#include "lti/parallel_errors.hpp"

namespace rths::simulation {

namespace {

// The excitation's time step must equal 1 / sample_rate_hz to this relative precision.
constexpr double kRateMatchRelative = 1e-9;
using lti::kTwoPi;
// Divergence scale when the response stays at rest during the excitation.
constexpr double kRestingScale = 1e-12;

// The nearest integer, halves away from zero (MATLAB's round) by truncation, which compiles to one
// instruction where std::round is a library call; beyond 2^52 every double is an integer already.
inline double RoundHalfAway(double v) {
  constexpr double kIntegral = 4503599627370496.0;  // 2^52
  return std::abs(v) < kIntegral ? static_cast<double>(static_cast<long long>(v + std::copysign(0.5, v))) : v;
}

// An A/D or D/A converter: quantised to the nearest multiple of `resolution` (`per_step` its
// inverse), then saturated at +- `range`, so that no output exceeds the range; a zero resolution
// or range is ideal.
inline double Convert(double v, double range, double resolution, double per_step) {
  if (resolution > 0.0) v = resolution * RoundHalfAway(v * per_step);
  if (range > 0.0) v = std::clamp(v, -range, range);
  return v;
}

// One channel's sensor noise, N(0, std^2) per sample, from std::mt19937_64 (whose sequence the C++
// standard fixes) seeded by std::seed_seq{seed, channel} (fixed by the standard too), turned into
// normals by Marsaglia's polar method written here: std::normal_distribution's algorithm is the
// library's choice, and the same seed must give the same noise on every platform.
std::vector<double> GaussianNoise(std::size_t n, double std_dev, std::uint64_t seed, std::uint32_t channel) {
  if (!(std_dev > 0.0)) return {};
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32), channel};
  std::mt19937_64 generator(seq);
  auto uniform = [&] { return static_cast<double>(generator() >> 11) * 0x1.0p-53; };  // [0, 1)
  std::vector<double> out(n);
  for (std::size_t k = 0; k < n;) {
    const double v1 = 2.0 * uniform() - 1.0, v2 = 2.0 * uniform() - 1.0;
    const double s = v1 * v1 + v2 * v2;
    if (!(s > 0.0 && s < 1.0)) continue;
    const double f = std_dev * std::sqrt(-2.0 * std::log(s) / s);
    out[k++] = v1 * f;
    if (k < n) out[k++] = v2 * f;
  }
  return out;
}

double PeakAbs(const std::vector<double>& x, std::size_t n) {
  double peak = 0.0;
  for (std::size_t k = 0; k < std::min(n, x.size()); ++k) peak = std::max(peak, std::abs(x[k]));
  return peak;
}

}  // namespace

struct VirtualRths::Workspace {
  std::vector<double> desired;                   // x_d over the run (the verdict's signal)
  std::vector<double> measured;                  // x_m as measured over the record
  std::vector<std::vector<double>> storeys;      // MDOF: every storey over the record
};

class VirtualRths::WorkspacePool {
 public:
  std::unique_ptr<Workspace> Take() {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return std::make_unique<Workspace>();
    std::unique_ptr<Workspace> w = std::move(free_.back());
    free_.pop_back();
    return w;
  }
  void Give(std::unique_ptr<Workspace> w) {
    const std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(w));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<Workspace>> free_;
};

void VirtualRthsOptions::Validate() const {
  stability::LoopSampledDataOptions s;
  s.sample_rate_hz = sample_rate_hz;
  s.conventions = conventions;
  s.Validate();
  if (!(std::isfinite(divergence_factor) && divergence_factor > 1.0))
    throw std::invalid_argument(fmt::format("VirtualRthsOptions::divergence_factor = {:g}: must be finite and > 1", divergence_factor));
  if (controller.present() && std::abs(controller.sample_rate_hz / sample_rate_hz - 1.0) > kRateMatchRelative)
    throw std::invalid_argument(fmt::format("VirtualRthsOptions::controller.sample_rate_hz = {:g} Hz: must be the loop's rate {:g} Hz",
                                            controller.sample_rate_hz, sample_rate_hz));
  verdict.Validate();
}

PhysicalPlant PhysicalPlantAt(const model::LoopDescription& loop, const model::ParameterValues& values) {
  PhysicalPlant p;
  const bool coefficients = loop.Box().coefficient_box && !values.empty();
  if (coefficients) {
    const lti::TransferFunction g = loop.PlantPolynomialsAt(values);
    const double lead = g.den().leading();
    p.plant = lti::TransferFunction(g.num() * (1.0 / lead), g.den() * (1.0 / lead));
    p.delay_s = loop.DelayAt();
    if (loop.is_mdof()) p.impedance = loop.ImpedanceAt();
    return p;
  }
  p.plant = loop.PlantAt(values);
  p.delay_s = loop.DelayAt(values);
  if (loop.is_mdof()) p.impedance = loop.ImpedanceAt(values);
  return p;
}

PhysicalPlant WithEffects(PhysicalPlant plant, const std::vector<model::ActuatorEffect>& effects) {
  for (const auto& e : effects) {
    e.Validate();
    switch (e.kind) {
      case model::EffectKind::kTransportDelay: plant.delay_s += e.Param("delay_s"); break;
      case model::EffectKind::kBacklash: plant.backlash_width += e.Param("width"); break;
      case model::EffectKind::kExtraLag:
      case model::EffectKind::kResonance:
      case model::EffectKind::kGainError: plant.plant = plant.plant * e.RationalFactor(); break;
      case model::EffectKind::kNoise:
      case model::EffectKind::kNone: break;
    }
  }
  return plant;
}

std::optional<PhysicalPlant> TruePlantOf(const model::LoopDescription& loop, const std::optional<model::ServoModel>& true_servo,
                                         const std::vector<model::ActuatorEffect>& effects) {
  const bool changes_plant = true_servo || std::any_of(effects.begin(), effects.end(), [](const model::ActuatorEffect& e) {
                               return e.kind != model::EffectKind::kNone && e.kind != model::EffectKind::kNoise;
                             });
  if (!changes_plant) return std::nullopt;
  PhysicalPlant p = PhysicalPlantAt(loop);
  if (true_servo) p.plant = true_servo->TransferFunction();
  return WithEffects(p, effects);
}

double EffectNoiseRms(const std::vector<model::ActuatorEffect>& effects) {
  double variance = 0.0;
  for (const auto& e : effects)
    if (e.kind == model::EffectKind::kNoise) variance += e.Param("rms") * e.Param("rms");
  return std::sqrt(variance);
}

model::InstrumentationDescription WithEffectNoise(model::InstrumentationDescription ins, bool ins_runs, double rms, std::uint64_t seed_alone,
                                                  double sample_rate_hz) {
  if (!(rms > 0.0)) return ins;
  if (!ins_runs) {
    ins = model::InstrumentationDescription{};
    ins.present = true;
    ins.noise_seed = seed_alone;
  }
  ins.displacement_noise_rms = std::hypot(ins.DisplacementNoiseStd(1.0 / sample_rate_hz), rms);
  ins.displacement_noise_power.reset();
  return ins;
}

VirtualRths::VirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                                 model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator, GroundMotion excitation,
                                 VirtualRthsOptions options)
    : structure_(structure), term_(term), compensator_(compensator), excitation_(std::move(excitation)), options_(std::move(options)) {
  structure_.Validate();
  // The controller rate must resolve the structure and the actuator.
  if (!(options_.sample_rate_hz > 2.0 * structure_.natural_frequency_hz))
    throw std::invalid_argument(fmt::format("VirtualRthsOptions::sample_rate_hz = {:g} Hz: must be > twice the natural frequency {:g} Hz",
                                            options_.sample_rate_hz, structure_.natural_frequency_hz));
  double f_max = structure_.natural_frequency_hz;
  for (const auto& p : actuator.den().Roots()) f_max = std::max(f_max, std::abs(p) / kTwoPi);
  if (!(options_.sample_rate_hz > 2.0 * f_max))
    throw std::invalid_argument(fmt::format(
        "VirtualRthsOptions::sample_rate_hz = {:g} Hz: must be > twice the highest frequency of interest {:.4g} Hz (structure, actuator "
        "poles)",
        options_.sample_rate_hz, f_max));
  nominal_ = PhysicalPlant{actuator, delay_s, {}};
  Setup();
  SolveReferenceAndNoise([this] { return std::vector<std::vector<double>>{SolveReferenceResponse(structure_, excitation_).displacement}; });
}

VirtualRths::VirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                                 const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator,
                                 GroundMotion excitation, VirtualRthsOptions options,
                                 const std::optional<lti::Polynomial>& substructure_impedance)
    : mdof_(true), mdof_structure_(structure), substructure_impedance_(substructure_impedance.value_or(impedance)), compensator_(compensator),
      excitation_(std::move(excitation)), options_(std::move(options)) {
  if (options_.scheme != model::IntegrationScheme::kCentralDifference)
    throw std::invalid_argument("virtual RTHS of an MDOF loop: the integrator must be central_difference (got " +
                                model::to_string(options_.scheme) + ")");
  nominal_ = PhysicalPlant{actuator, delay_s, impedance};
  Setup();
  SolveReferenceAndNoise([this] { return SolveMdofReferenceResponse(mdof_structure_, excitation_).displacement; });
}

// The reference structure's response and the sensor noise are independent of each other and of
// everything else of the set-up, and are its two costly parts (an ode5 solve over the record; two
// channels of Gaussian samples): on two cores they are computed side by side. Each result is the
// same whichever thread computes it (the noise is one seeded generator per channel).
void VirtualRths::SolveReferenceAndNoise(const std::function<std::vector<std::vector<double>>()>& reference) {
  const model::InstrumentationDescription& ins = options_.instrumentation;
  lti::ParallelErrors errors;
#pragma omp parallel sections num_threads(2)
  {
#pragma omp section
    errors.Run([&] { reference_storeys_ = reference(); });
#pragma omp section
    errors.Run([&] {
      if (!instrumented_) return;
      displacement_noise_ = GaussianNoise(excitation_.size(), instrumentation_.displacement_noise_std_m, ins.noise_seed, 1);
      force_noise_ = GaussianNoise(excitation_.size(), instrumentation_.force_noise_std_n, ins.noise_seed, 2);
    });
  }
  errors.Rethrow();
}

void VirtualRths::Setup() {
  workspaces_ = std::make_shared<WorkspacePool>();
  options_.Validate();
  excitation_.Validate();
  const double T = 1.0 / options_.sample_rate_hz;
  if (std::abs(excitation_.time_step_s * options_.sample_rate_hz - 1.0) > kRateMatchRelative)
    throw std::invalid_argument(fmt::format("ground motion {}: time step {:g} s does not match the controller rate {:g} Hz (resample it to dt = {:g} s)",
                                            excitation_.source, excitation_.time_step_s, options_.sample_rate_hz, T));
  if (compensator_ && (!compensator_->is_discrete() || std::abs(compensator_->sample_time_s() - T) > 1e-12 * T))
    throw std::invalid_argument(fmt::format("virtual RTHS: the compensator must be discrete with sample time {:g} s", T));
  const model::ControllerDescription& c = options_.controller;
  if (c.present()) {
    if (c.feedback) feedback_ = c.Discrete(c.feedback);
    feedforward_ = c.Discrete(c.feedforward);
  }
  recursion_ = MakeRecursion(nominal_);
  if (mdof_) {
    // x_{k+1} = L^{-1} (-M 1 ag - K_n x_k + M_n (2 x_k - x_{k-1})/T^2 + C_n x_{k-1}/(2T) - e_i f),
    // L = M_n/T^2 + C_n/(2T), as the central difference of M_n x'' + C_n x' + K_n x = -M 1 ag - e_i f.
    const int i = mdof_structure_.interface_dof;
    const model::MdofStructure numerical = mdof_structure_.WithoutSpecimen(substructure_impedance_);
    const Eigen::MatrixXd &mn = numerical.mass, &cn = numerical.damping, &kn = numerical.stiffness;
    const Eigen::PartialPivLU<Eigen::MatrixXd> lead(mn / (T * T) + cn / (2.0 * T));
    const Eigen::MatrixXd a = lead.solve(2.0 * mn / (T * T) - kn), b = lead.solve(cn / (2.0 * T) - mn / (T * T));
    const Eigen::VectorXd g = -lead.solve(mdof_structure_.mass * Eigen::VectorXd::Ones(mn.rows()));
    const Eigen::VectorXd h = -lead.solve(Eigen::VectorXd::Unit(mn.rows(), i));
    const auto n = static_cast<std::size_t>(mn.rows());
    cd_a_.resize(n * n);
    cd_b_.resize(n * n);
    cd_g_.resize(n);
    cd_h_.resize(n);
    for (std::size_t r = 0; r < n; ++r) {
      const auto er = static_cast<Eigen::Index>(r);
      cd_g_[r] = g[er];
      cd_h_[r] = h[er];
      for (std::size_t q = 0; q < n; ++q) {
        cd_a_[r * n + q] = a(er, static_cast<Eigen::Index>(q));
        cd_b_[r * n + q] = b(er, static_cast<Eigen::Index>(q));
      }
    }
  }
  std::size_t last = 0;
  for (std::size_t k = 0; k < excitation_.size(); ++k)
    if (excitation_.acceleration_m_s2[k] != 0.0) last = k + 1;
  excitation_end_s_ = static_cast<double>(last) * T;
  record_samples_ = options_.record_samples > 0 ? std::min(options_.record_samples, excitation_.size()) : last;
  const model::InstrumentationDescription& ins = options_.instrumentation;
  instrumented_ = options_.instrumentation_enabled && ins.present;
  instrumentation_ = InstrumentationSummary{};
  if (instrumented_) {
    instrumentation_.enabled = true;
    instrumentation_.displacement_noise_std_m = ins.DisplacementNoiseStd(T);
    instrumentation_.force_noise_std_n = ins.ForceNoiseStd(T);
    instrumentation_.converter_range = ins.converter_range.value_or(0.0);
    instrumentation_.converter_resolution = ins.Resolution();
    instrumentation_.force_converter_range = ins.force_converter_range.value_or(0.0);
    instrumentation_.force_converter_resolution = ins.force_converter_resolution.value_or(0.0);
    instrumentation_.noise_seed = ins.noise_seed;  // the noise itself: SolveReferenceAndNoise
  }
}

VirtualRths::Recursion VirtualRths::MakeRecursion(const PhysicalPlant& plant) const {
  const double T = 1.0 / options_.sample_rate_hz;
  const stability::DelayedZeroOrderHold zoh(plant.plant, plant.delay_s, T);
  Recursion r;
  r.order = static_cast<int>(zoh.phi().rows());
  const auto n = static_cast<std::size_t>(r.order);
  r.phi.resize(n * n);
  r.gamma0.resize(n);
  r.gamma1.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto ei = static_cast<Eigen::Index>(i);
    r.gamma0[i] = zoh.gamma0()[ei];
    r.gamma1[i] = zoh.gamma1()[ei];
    for (std::size_t j = 0; j < n; ++j) r.phi[i * n + j] = zoh.phi()(ei, static_cast<Eigen::Index>(j));
  }
  r.whole_steps = zoh.delay().whole_steps;
  Eigen::RowVectorXd c;
  zoh.Output(zoh.actuator().num(), &c, &r.d_x);
  r.c_x.assign(c.data(), c.data() + c.size());
  const lti::Polynomial force_polynomial = mdof_ ? plant.impedance : model::SpecimenPolynomial(structure_, term_);
  const lti::Polynomial p = zoh.actuator().num() * force_polynomial;
  r.has_force = p.degree() <= zoh.actuator().den().degree();
  if (options_.conventions.specimen_force == "measured" && !r.has_force)
    throw std::invalid_argument(fmt::format(
        "[sampled_data] specimen_force = \"measured\": the actuator's relative degree {} is below the specimen impedance's degree {}, so "
        "the physical force holds impulses at the command steps and no load cell samples it; use \"reconstructed\"",
        zoh.actuator().den().degree() - zoh.actuator().num().degree(), force_polynomial.degree()));
  if (r.has_force) {
    zoh.Output(p, &c, &r.d_f);
    r.c_f.assign(c.data(), c.data() + c.size());
  }
  return r;
}

VirtualRthsSummary VirtualRths::Run(double scale) const { return RunWith(scale, nominal_, recursion_); }

VirtualRthsSummary VirtualRths::Run(double scale, const PhysicalPlant& plant) const {
  if (!(std::isfinite(plant.backlash_width) && plant.backlash_width >= 0.0))
    throw std::invalid_argument(fmt::format("virtual RTHS: backlash width {:g}: must be finite and >= 0", plant.backlash_width));
  if (plant.backlash_width > 0.0 && options_.conventions.specimen_force == "measured")
    throw std::invalid_argument("virtual RTHS: backlash with [sampled_data] specimen_force = \"measured\": the load cell's force of a plant "
                                "with play is not simulated; use \"reconstructed\"");
  if (mdof_ && plant.impedance.degree() > 2)
    throw std::invalid_argument(fmt::format("virtual RTHS: the physical specimen's impedance has degree {}: must be <= 2", plant.impedance.degree()));
  return RunWith(scale, plant, MakeRecursion(plant));
}

VirtualRthsSummary VirtualRths::RunWith(double scale, const PhysicalPlant& plant, const Recursion& rec) const {
  if (!std::isfinite(scale) || scale < 0.0) throw std::invalid_argument(fmt::format("virtual RTHS specimen scale = {:g}: must be >= 0", scale));
  const auto start = std::chrono::steady_clock::now();
  const double T = excitation_.time_step_s;
  const bool measured = options_.conventions.specimen_force == "measured";
  const auto d = static_cast<std::size_t>(options_.conventions.computation_delay_steps);
  const auto m = static_cast<std::size_t>(rec.whole_steps);
  // The numerical substructure.
  std::optional<model::SubstructureIntegrator> sdof;
  std::optional<model::SpecimenForceFilter> filter;
  std::size_t storeys = 1;
  std::size_t i_dof = 0;
  double z0 = 0.0, z1 = 0.0, z2 = 0.0;  // MDOF: the physical specimen's impedance
  if (!mdof_) {
    if (scale > 1.0 || (term_ == model::SpecimenTerm::kMass && !(scale < 1.0)))
      throw std::invalid_argument(fmt::format("virtual RTHS ratio p = {:g}: must be in [0, 1] (mass term: < 1)", scale));
    sdof.emplace(structure_, term_, scale, options_.scheme, T);
    filter.emplace(structure_, term_, scale, T);
  } else {
    storeys = mdof_structure_.dofs();
    i_dof = static_cast<std::size_t>(mdof_structure_.interface_dof);
    z0 = plant.impedance[0];
    z1 = plant.impedance[1];
    z2 = plant.impedance[2];
  }
  std::vector<double> x(storeys, 0.0), x_prev(storeys, 0.0), x_next(storeys, 0.0);
  DifferenceEquation compensator = compensator_ ? DifferenceEquation(*compensator_) : DifferenceEquation();
  const bool controlled = feedforward_.has_value();
  DifferenceEquation feedforward = controlled ? DifferenceEquation(*feedforward_) : DifferenceEquation();
  DifferenceEquation feedback = feedback_ ? DifferenceEquation(*feedback_) : DifferenceEquation();
  const bool instrumented = instrumented_;
  const InstrumentationSummary& ins = instrumentation_;
  const bool x_noise = !displacement_noise_.empty(), f_noise = !force_noise_.empty();
  const double capacity = options_.instrumentation.force_capacity_n.value_or(0.0);
  const bool check_capacity = mdof_ && options_.instrumentation.force_capacity_n.has_value();
  const std::vector<double>& ag = excitation_.acceleration_m_s2;
  const std::size_t n = ag.size();
  const std::size_t record = record_samples_;
  VirtualRthsSummary s;
  s.scale = scale;
  s.time_step_s = T;
  s.excitation_end_s = excitation_end_s_;
  s.steps_requested = n;
  s.conventions = stability::DescribeConventions(options_.conventions);
  s.controller = controlled;
  s.instrumentation = ins;
  if (check_capacity) s.force_capacity_n = capacity;
  const bool keep = options_.keep_histories;
  // x_d for the verdict and the criteria's signals over the record in a workspace of the pool,
  // written where the criteria read them; the delayed commands and forces in rings of the delays'
  // length.
  struct Lease {
    WorkspacePool& pool;
    std::unique_ptr<Workspace> w;
    ~Lease() { pool.Give(std::move(w)); }
  } lease{*workspaces_, workspaces_->Take()};
  std::vector<double>& desired = lease.w->desired;
  desired.resize(n);
  lease.w->measured.resize(record);
  double* measured_record = lease.w->measured.data();
  lease.w->storeys.resize(mdof_ ? storeys : 0);
  std::vector<double*> storey_record;
  for (auto& row : lease.w->storeys) {
    row.resize(record);
    storey_record.push_back(row.data());
  }
  // Rings of the delays' length, zero before the start: u_j in slot j mod (m + 2), f_j in slot
  // j mod (d + 1); a slot not yet written holds the zero of the time before the start.
  std::vector<double> command_ring(m + 2, 0.0), force_ring(d + 1, 0.0);
  const std::size_t command_slots = m + 2, force_slots = d + 1;
  std::size_t command_head = 0, force_head = 0;  // k mod the ring's length
  auto command = [&](std::size_t back) {  // u_{k - back}, back <= m + 1
    const std::size_t i = command_head + command_slots - back;
    return command_ring[i >= command_slots ? i - command_slots : i];
  };
  const double x_per_step = ins.converter_resolution > 0.0 ? 1.0 / ins.converter_resolution : 0.0;
  const double f_per_step = ins.force_converter_resolution > 0.0 ? 1.0 / ins.force_converter_resolution : 0.0;
  // Peaks in locals (the loop keeps them in registers).
  double peak_desired = 0.0, peak_achieved = 0.0, peak_error = 0.0;
  VirtualRthsHistories h;
  if (keep) {
    for (auto* v : {&h.command, &h.specimen_force, &h.achieved_displacement, &h.target, &h.measured_displacement}) v->resize(n);
    if (mdof_) {
      h.storey_displacement.assign(storeys, std::vector<double>(n));
      h.physical_force.resize(n);
    }
  }
  s.peak_storey_displacement.assign(storeys, 0.0);
  const std::size_t order = static_cast<std::size_t>(rec.order);
  std::vector<double> state(order, 0.0), next_state(order, 0.0);
  const double* phi = rec.phi.data();
  auto dot = [&](const std::vector<double>& row) {
    double v = 0.0;
    for (std::size_t j = 0; j < order; ++j) v += row[j] * state[j];
    return v;
  };
  // u_j for j in (k - m - 2, k]: ring index j mod (m + 2); zero before the start.
  double xd = 0.0, xm1 = 0.0, xm2 = 0.0;  // x_d,k; measured x_m,k-1, x_m,k-2
  double xt1 = 0.0, xt2 = 0.0;            // the plant's x_m,k-1, x_m,k-2 (its force when the plant cannot give it exactly)
  double peak_excitation = 0.0, sum_err2 = 0.0, sum_xd2 = 0.0, sum_ref_err2 = 0.0, sum_ref2 = 0.0, peak_reference = 0.0, peak_force = 0.0;
  const std::vector<double>* reference = reference_storeys_.empty() ? nullptr : &reference_storeys_[mdof_ ? i_dof : 0];
  // Backlash: the play operator on the plant's displacement (initial output 0); the specimen's
  // force then comes from the displacement it sees, not from the plant's state.
  const bool play = plant.backlash_width > 0.0;
  const double half_play = 0.5 * plant.backlash_width;
  double backlash = 0.0;
  const bool exact_force = rec.has_force && !play;
  std::size_t k = 0;
  for (; k < n; ++k) {
    const double held = command(m + 1);  // the delayed input just before k T
    double xm = dot(rec.c_x) + rec.d_x * held;
    if (play) xm = backlash = std::clamp(backlash, xm - half_play, xm + half_play);
    const double f_plant = rec.has_force ? dot(rec.c_f) + rec.d_f * held : 0.0;
    double xm_measured = xm;
    if (instrumented)
      xm_measured = Convert(x_noise ? xm + displacement_noise_[k] : xm, ins.converter_range, ins.converter_resolution, x_per_step);
    if (mdof_) {
      const double f_physical = exact_force ? f_plant : z0 * xm + z1 * (xm - xt1) / T + z2 * (xm - 2.0 * xt1 + xt2) / (T * T);
      xt2 = xt1;
      xt1 = xm;
      peak_force = std::max(peak_force, std::abs(f_physical));
      if (keep) h.physical_force[k] = f_physical;
      if (check_capacity && !s.capacity_exceeded && std::abs(f_physical) > capacity) {
        s.capacity_exceeded = true;
        s.capacity_exceeded_at_s = static_cast<double>(k) * T;
      }
    }
    double f = 0.0;
    if (measured) {
      double load_cell = f_plant;
      if (instrumented)
        load_cell = Convert(f_noise ? f_plant + force_noise_[k] : f_plant, ins.force_converter_range, ins.force_converter_resolution,
                            f_per_step);
      f = scale * load_cell;
    } else if (!mdof_) {
      f = filter->Step(xm_measured);
    } else {
      f = scale * (z0 * xm_measured + z1 * (xm_measured - xm1) / T + z2 * (xm_measured - 2.0 * xm1 + xm2) / (T * T));
    }
    xm2 = xm1;
    xm1 = xm_measured;
    force_ring[force_head] = f;
    force_head = force_head + 1 == force_slots ? 0 : force_head + 1;
    const double f_used = force_ring[force_head];  // f_{k-d}: the slot written next
    double x_desired_next = 0.0;
    if (!mdof_) {
      x_desired_next = sdof->Step(ag[k], f_used);
    } else {
      // x holds x_k here (x_d,k at the interface DOF).
      for (std::size_t i = 0; i < storeys; ++i) {
        const double xi = x[i];
        s.peak_storey_displacement[i] = std::max(s.peak_storey_displacement[i], std::abs(xi));
        if (k < record) storey_record[i][k] = xi;
        if (keep) h.storey_displacement[i][k] = xi;
      }
      for (std::size_t r = 0; r < storeys; ++r) {
        double v = cd_g_[r] * ag[k] + cd_h_[r] * f_used;
        const double* a = &cd_a_[r * storeys];
        const double* b = &cd_b_[r * storeys];
        for (std::size_t q = 0; q < storeys; ++q) v += a[q] * x[q] + b[q] * x_prev[q];
        x_next[r] = v;
      }
      x_prev.swap(x);
      x.swap(x_next);
      x_desired_next = x[i_dof];
    }
    const double target = compensator.Step(x_desired_next);
    double u = target;
    if (controlled) {
      const double y_p = feedforward.Step(target);
      u = feedback_ ? feedback.Step(y_p - xm_measured) : y_p;
    }
    if (instrumented) u = Convert(u, ins.converter_range, ins.converter_resolution, x_per_step);
    command_ring[command_head] = u;
    desired[k] = xd;
    if (k < record) measured_record[k] = xm_measured;
    if (keep) {
      h.command[k] = u;
      h.specimen_force[k] = f;
      h.achieved_displacement[k] = xm;
      h.target[k] = target;
      h.measured_displacement[k] = xm_measured;
    }
    sum_err2 += (xm - xd) * (xm - xd);
    sum_xd2 += xd * xd;
    peak_error = std::max(peak_error, std::abs(xm - xd));
    if (reference) {
      const double r = (*reference)[k];
      sum_ref_err2 += (xd - r) * (xd - r);
      sum_ref2 += r * r;
      peak_reference = std::max(peak_reference, std::abs(r));
    }
    peak_desired = std::max(peak_desired, std::abs(xd));
    peak_achieved = std::max(peak_achieved, std::abs(xm));
    const double t = static_cast<double>(k) * T;
    if (t <= excitation_end_s_) peak_excitation = std::max(peak_excitation, std::abs(xd));
    const bool beyond = t > excitation_end_s_ && std::abs(xd) > options_.divergence_factor * std::max(peak_excitation, kRestingScale);
    if (!std::isfinite(xd) || beyond) {
      s.diverged = true;
      ++k;
      break;
    }
    const double u1 = command(m + 1), u0 = command(m);
    command_head = command_head + 1 == command_slots ? 0 : command_head + 1;
    for (std::size_t i = 0; i < order; ++i) {
      double v = rec.gamma1[i] * u1 + rec.gamma0[i] * u0;
      const double* row = phi + i * order;
      for (std::size_t j = 0; j < order; ++j) v += row[j] * state[j];
      next_state[i] = v;
    }
    state.swap(next_state);
    xd = x_desired_next;
  }
  s.steps = k;
  s.peak_desired = peak_desired;
  s.peak_achieved = peak_achieved;
  s.tracking_peak_error = peak_error;
  desired.resize(k);
  if (!mdof_) s.peak_storey_displacement[0] = s.peak_desired;
  if (mdof_) s.peak_specimen_force_n = peak_force;
  s.tracking_nrmse = sum_xd2 > 0.0 ? std::sqrt(sum_err2 / sum_xd2) : 0.0;
  if (reference) {
    s.peak_reference = peak_reference;
    s.reference_nrmse = sum_ref2 > 0.0 ? std::sqrt(sum_ref_err2 / sum_ref2) : 0.0;
    for (const auto& row : reference_storeys_) s.peak_reference_storey_displacement.push_back(PeakAbs(row, k));
  }
  if (s.diverged) s.divergence_time_s = static_cast<double>(k - 1) * T;
  s.verdict = JudgeStability(desired, T, excitation_end_s_, s.diverged, options_.verdict);
  s.stable = s.verdict.stable;
  // The criteria over the record's own samples.
  if (k < record) {
    s.evaluation_message = fmt::format("the run stopped at t = {:.4f} s, before the record's end at {:.4f} s: no criteria", s.divergence_time_s,
                                       static_cast<double>(record) * T);
  } else {
    EvaluationSignalsView e;
    e.sample_time_s = T;
    e.samples = record;
    e.measured = measured_record;
    e.target = desired.data();
    if (mdof_)
      e.storeys.assign(storey_record.begin(), storey_record.end());
    else
      e.storeys.push_back(desired.data());
    // J4-J9 compare the first storey with x_m: the benchmark's physical substructure is at DOF 1.
    const bool first_storey = !mdof_ || i_dof == 0;
    if (first_storey)
      for (const auto& row : reference_storeys_) e.reference.push_back(row.data());
    try {
      s.evaluation = ComputeEvaluationCriteria(e);
      s.evaluation_samples = record;
      if (!first_storey) s.evaluation_message = "J4-J9 need the physical substructure at DOF 1 (the benchmark's first storey)";
    } catch (const std::invalid_argument& error) {
      s.evaluation_message = error.what();
    }
  }
  if (keep) {
    h.ground_acceleration_m_s2.assign(ag.begin(), ag.begin() + static_cast<std::ptrdiff_t>(k));
    for (auto* v : {&h.command, &h.specimen_force, &h.achieved_displacement, &h.target, &h.measured_displacement}) v->resize(k);
    for (auto& row : h.storey_displacement) row.resize(k);
    if (mdof_) h.physical_force.resize(k);
    if (!mdof_) h.storey_displacement = {desired};
    h.desired_displacement = desired;
    for (const auto& row : reference_storeys_) h.reference_storey_displacement.emplace_back(row.begin(), row.begin() + static_cast<std::ptrdiff_t>(k));
    if (reference) h.reference_displacement = h.reference_storey_displacement[mdof_ ? i_dof : 0];
    s.histories = std::move(h);
  }
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string VirtualRthsSummary::BriefReport() const {
  return fmt::format("scale {:g}: {} (growth rate {:.4g} 1/s, {}), peak desired {:.4g}, peak achieved {:.4g}, tracking NRMSE {:.3g}", scale,
                     stable ? "stable" : "UNSTABLE", verdict.growth_rate_per_s, to_string(verdict.status), peak_desired, peak_achieved,
                     tracking_nrmse);
}

std::string VirtualRthsSummary::FullReport() const {
  std::ostringstream out;
  out << fmt::format("virtual RTHS of the loop, specimen scale {:g}\n", scale);
  out << fmt::format("  conventions:    {}\n", conventions);
  if (controller) out << "  controller:     discrete tracking controller around the plant (u from the measured x_m, applied at once)\n";
  if (instrumentation.enabled)
    out << fmt::format("  instrumentation: noise {:.4g} m and {:.4g} N per sample (seed {}), A/D and D/A {} / {}, force A/D {} / {}\n",
                       instrumentation.displacement_noise_std_m, instrumentation.force_noise_std_n, instrumentation.noise_seed,
                       instrumentation.converter_range > 0.0 ? fmt::format("+-{:g} m", instrumentation.converter_range) : "no range",
                       instrumentation.converter_resolution > 0.0 ? fmt::format("{:.4g} m", instrumentation.converter_resolution) : "exact",
                       instrumentation.force_converter_range > 0.0 ? fmt::format("+-{:g} N", instrumentation.force_converter_range) : "no range",
                       instrumentation.force_converter_resolution > 0.0 ? fmt::format("{:.4g} N", instrumentation.force_converter_resolution)
                                                                        : "exact");
  out << fmt::format("  run:            {} samples at dt = {:g} s{}\n", steps, time_step_s, diverged ? " (stopped: diverged)" : "");
  out << fmt::format("  verdict:        {} -- {}\n", stable ? "stable" : "UNSTABLE", verdict.message);
  out << fmt::format("  excitation end: {:.3f} s\n", excitation_end_s);
  if (diverged) out << fmt::format("  diverged at:    t = {:.4f} s\n", divergence_time_s);
  out << fmt::format("  peak desired:   {:.6g}\n  peak achieved:  {:.6g}\n", peak_desired, peak_achieved);
  if (std::isfinite(peak_reference)) out << fmt::format("  peak reference: {:.6g}\n", peak_reference);
  if (peak_storey_displacement.size() > 1) {
    out << "  peak storeys:  ";
    for (double v : peak_storey_displacement) out << fmt::format(" {:.6g}", v);
    out << "\n";
    if (!peak_reference_storey_displacement.empty()) {
      out << "  peak reference storeys:";
      for (double v : peak_reference_storey_displacement) out << fmt::format(" {:.6g}", v);
      out << "\n";
    }
  }
  out << fmt::format("  tracking:       NRMSE {:.4g}, peak error {:.4g}\n", tracking_nrmse, tracking_peak_error);
  if (std::isfinite(reference_nrmse))
    out << fmt::format("  vs reference:   NRMSE {:.4g} (desired displacement against the whole structure)\n", reference_nrmse);
  if (std::isfinite(peak_specimen_force_n))
    out << fmt::format("  specimen force: peak {:.6g} N{}\n", peak_specimen_force_n,
                       std::isfinite(force_capacity_n)
                           ? fmt::format(", capacity {:g} N {}", force_capacity_n,
                                         capacity_exceeded ? fmt::format("EXCEEDED first at t = {:.4f} s", capacity_exceeded_at_s) : "not exceeded")
                           : std::string());
  if (evaluation_samples > 0) {
    out << fmt::format("  evaluation criteria over the record ({} samples, {:.3f} s):\n", evaluation_samples,
                       static_cast<double>(evaluation_samples) * time_step_s);
    out << FormatEvaluationTable(evaluation, "    ");
    if (!evaluation_message.empty()) out << "    (" << evaluation_message << ")\n";
  } else if (!evaluation_message.empty()) {
    out << "  evaluation criteria: none (" << evaluation_message << ")\n";
  }
  return out.str();
}

std::string VirtualRthsSummary::HistoriesCsv() const {
  const auto& h = histories;
  if (h.desired_displacement.size() != steps) throw std::logic_error("VirtualRthsSummary::HistoriesCsv: histories were not kept");
  auto cell = [this](const std::vector<double>& v, std::size_t k) {
    return v.size() == steps ? fmt::format("{:.9g}", v[k]) : std::string();
  };
  std::string out =
      "time_s,ground_acceleration_m_s2,desired_displacement_m,command_m,achieved_displacement_m,specimen_force,reference_displacement_m,"
      "target_m,measured_displacement_m,physical_specimen_force_n";
  for (std::size_t i = 0; i < h.storey_displacement.size(); ++i) out += fmt::format(",storey_{}_m", i + 1);
  for (std::size_t i = 0; i < h.reference_storey_displacement.size(); ++i) out += fmt::format(",reference_storey_{}_m", i + 1);
  out += "\n";
  for (std::size_t k = 0; k < steps; ++k) {
    out += fmt::format("{:.6f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{},{},{},{}", static_cast<double>(k) * time_step_s,
                       h.ground_acceleration_m_s2[k], h.desired_displacement[k], h.command[k], h.achieved_displacement[k], h.specimen_force[k],
                       cell(h.reference_displacement, k), cell(h.target, k), cell(h.measured_displacement, k), cell(h.physical_force, k));
    for (const auto& row : h.storey_displacement) out += "," + cell(row, k);
    for (const auto& row : h.reference_storey_displacement) out += "," + cell(row, k);
    out += "\n";
  }
  return out;
}

VirtualRths MakeVirtualRths(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                    GroundMotion excitation, VirtualRthsOptions options, const std::optional<SdofSite>& site) {
  options.sample_rate_hz = loop.compensator.sample_rate_hz;
  options.conventions = loop.sampled_data;
  options.controller = loop.controller;
  options.instrumentation = loop.instrumentation;
  try {
    const PhysicalPlant plant = PhysicalPlantAt(loop);
    if (loop.is_mdof()) {
      if (site) throw std::invalid_argument("an MDOF loop takes its structure from the loop file, not an SDOF site");
      return VirtualRths(plant.plant, plant.delay_s, *loop.mdof, plant.impedance, compensator, std::move(excitation), std::move(options));
    }
    if (!site) throw std::invalid_argument("an SDOF loop needs its structure (natural frequency, damping ratio) and specimen term");
    return VirtualRths(plant.plant, plant.delay_s, site->structure, site->term, compensator, std::move(excitation), std::move(options));
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    if (what.rfind(loop.source, 0) == 0) throw;
    throw std::invalid_argument(loop.source + ": " + what);
  }
}

}  // namespace rths::simulation
