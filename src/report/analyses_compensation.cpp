// The analyses of the compensators (Fig. 9, Table 2, Eqs. 17-20) and the one path from a study's
// keys to a compensator.

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "compensation/compensator.hpp"
#include "compensation/compensator_settings.hpp"
#include "compensation/loop_compensator.hpp"

namespace rths::report::detail {

namespace {


compensation::CompensatorOptions Options(const std::string& name, const ServoSpec& servo, const Study& study) {
  return CompensatorChoiceFor(name, servo, study).options;
}

}  // namespace

compensation::CompensatorChoice CompensatorChoiceFor(const std::string& name, const ServoSpec& servo, const Study& study) {
  compensation::CompensatorSettings s;
  s.kind = compensation::ParseCompensatorKind(name);
  s.sample_rate_hz = study.sample_rate_hz;
  // The servo's own keys first, then the study's [defaults] delay_steps, else the servo's estimate.
  if (servo.delay_steps > 0) {
    s.delay_steps = servo.delay_steps;
  } else if (servo.delay_s > 0.0) {
    s.delay_s = servo.delay_s;
  } else if (servo.estimate_delay) {
    s.estimate_exact = true;
  } else if (study.delay_steps > 0) {
    s.delay_steps = study.delay_steps;
  }
  return compensation::CompensatorOptionsFor(servo.Model(), s);
}

std::optional<lti::TransferFunction> ContinuousCompensator(const std::string& name, const ServoSpec& servo, const Study& study) {
  if (name == "none") return std::nullopt;
  return compensation::MakeCompensator(Options(name, servo, study)).continuous();
}

std::string CompensatorDesign(const ServoSpec& servo, const Study& study) {
  const auto lae = CompensatorChoiceFor("lae", servo, study);
  const auto ic = CompensatorChoiceFor("ic", servo, study);
  std::string how = lae.estimate ? " The delay is estimated from the servo model: " + lae.estimate->rule + "." : "";
  return fmt::format("Compensators at {:g} Hz: {} (Table 2, beta = 0, gamma = 0.5); IC and PLC (W1 = 3, W2 = 2) with {} delay "
                     "steps; each enters the loop as its Tustin equivalent.{}",
                     lae.options.sample_rate_hz, lae.Describe(), ic.options.DelaySteps(), how);
}

std::string CompensatorEquations(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  std::string L = "\\subsection*{Delay compensators (Table 2, Eqs.~17--20)}\n";
  const auto f = compensation::LaeTable2Formulas();
  LatexTable t;
  t.caption = "Table 2 of the paper, from the toolkit's symbolic LAE: coefficients of $C_{LAE}(z)$.";
  t.header = {"coefficient", "numerator", "denominator"};
  t.column_spec = "l>{\\raggedright\\arraybackslash}p{9cm}l";
  t.font_size = "\\scriptsize";
  for (std::size_t k = 0; k < f.numerator_latex.size(); ++k)
    t.rows.push_back({fmt::format("$z^{}$", 4 - k), "$" + f.numerator_latex[k] + "$", "$" + f.denominator_latex[k] + "$"});
  L += ToLatex(t);
  L += EscapeLatex(CompensatorDesign(sv, *ctx.study)) + "\n";
  for (const char* name : {"lae", "ic", "plc"}) {
    const auto c = compensation::MakeCompensator(Options(name, sv, *ctx.study));
    // The LAE's symbolic fraction is wider than the page: its coefficients are the table above.
    const std::string symbolic = std::string(name) == "lae" ? "(symbolic coefficients: the table above)\n"
                                                            : fmt::format("\\[ C(z) = {} \\]\n", c.latex());
    L += fmt::format("\\paragraph{{{}.}} {}\\[ C(z) = {} \\]\nDC gain $C(1) = {:.6f}$; Tustin equivalent agrees "
                     "with $C(z)$ (1~dB, 5$^\\circ$) up to {:.0f}~Hz.\n",
                     CompensatorLabel(name), symbolic, c.latex_numeric(), c.dc_gain(), c.agreement_limit_hz());
  }
  return L;
}

Section Compensators(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs) {
  // The compensators of a [[servo]] (the study's rate and delay keys, the servo's delay estimate)
  // or of a [[loop]] (each name as the loop file's [compensator] table with that kind: its rate and
  // delay keys, the loop's delay estimate; `custom` its own C(z)).
  const ServoSpec* sv = a.loop.empty() ? &ctx.study->Servo(a.servo) : nullptr;
  const model::LoopDescription* loop = sv ? nullptr : &ctx.study->Loop(a.loop).description;
  struct Built {
    std::string name;
    compensation::CompensatorChoice choice;
    compensation::Compensator compensator;
  };
  std::vector<Built> built;
  for (const auto& name : a.compensators) {
    if (name == "none") continue;
    if (sv) {
      auto choice = CompensatorChoiceFor(name, *sv, *ctx.study);
      auto c = compensation::MakeCompensator(choice.options);
      built.push_back({name, std::move(choice), std::move(c)});
    } else {
      auto c = compensation::MakeLoopCompensator(*loop, name);
      built.push_back({name, std::move(c.choice), std::move(c.compensator)});
    }
  }
  if (built.empty())
    throw std::invalid_argument("[[analysis]] '" + a.id + "': no compensator to draw (" +
                                (sv ? std::string("the list names none only") : "loop '" + a.loop + "' has compensator kind none") +
                                "); give compensators = [\"lae\", \"ic\", \"plc\"] or some of them");
  Section section;
  section.latex = Heading(a);
  const double rate = built.front().compensator.options().sample_rate_hz;
  const double nyquist = 0.5 * rate;
  const auto f = LogGrid(a.frequency_min_hz, std::min(a.frequency_max_hz, 0.999 * nyquist), a.points);
  FigureSpec spec;
  spec.id = a.id;
  spec.panels = 2;
  spec.height_cm = 11.0;
  spec.png_height_px = 850;
  spec.x = {{"Frequency [Hz]", "Frequency [Hz]"}, true, f.front(), f.back()};
  spec.panel_y = {Axis{{"Magnitude [dB]", "Magnitude [dB]"}, false, {}, {}}, Axis{{"Phase [deg]", "Phase [deg]"}, false, {}, {}}};
  spec.legend = "top left";
  const int fc = spec.data.AddColumn("frequency_hz", f);
  LatexTable t;
  t.caption = "The compensators: DC gain, stability of $C(z)$, and the highest frequency below which the Tustin equivalent "
              "agrees with $C(z)$ within 1~dB and 5$^\\circ$.";
  t.header = {"compensator", "DC gain", "poles inside unit circle", "agreement limit [Hz]", "symbolic vs numeric Tustin"};
  t.column_spec = "lrrrr";
  int ci = 0;
  const int drawn = static_cast<int>(built.size());
  // summary.json: each compensator as `rths compensator` writes it, with its design.
  nlohmann::json compensators = nlohmann::json::array();
  for (const Built& b : built) {
    const std::string& name = b.name;
    const compensation::CompensatorChoice& choice = b.choice;
    const compensation::Compensator& c = b.compensator;
    if (inputs && sv) inputs->compensators.push_back({a.id, sv->Model().coefficients(), name, choice.Describe(), choice.estimate, c});
    nlohmann::json cj = ChosenCompensatorJson(choice, c);
    cj["design"] = choice.Describe();
    compensators.push_back(std::move(cj));
    std::vector<std::complex<double>> hd, hc;
    for (double x : f) {
      hd.push_back(c.discrete().FrequencyResponse(kTwoPi * x));
      hc.push_back(c.continuous().FrequencyResponse(kTwoPi * x));
    }
    // Methods: 0 the discrete C(z), 1 its Tustin equivalent.
    auto add = [&](const std::vector<std::complex<double>>& h, const std::string& col, const Text& title, int method) {
      std::vector<double> m;
      for (const auto& v : h) m.push_back(20.0 * std::log10(std::abs(v)));
      Series s;
      s.x_column = fc;
      s.y_column = spec.data.AddColumn(col + "_magnitude_db", m);
      s.title = title;
      StyleCompensatorCurve(&s, ci, drawn, method);
      s.y_axis = 1;
      spec.series.push_back(s);
      s.y_column = spec.data.AddColumn(col + "_phase_deg", UnwrappedPhaseDeg(h));
      s.y_axis = 2;
      s.title = Text("");
      spec.series.push_back(s);
    };
    add(hd, name + "_discrete", Text(CompensatorLabel(name) + ", discrete C(z)", CompensatorLabel(name) + ", discrete $C(z)$"), 0);
    add(hc, name + "_tustin", Text(CompensatorLabel(name) + ", Tustin C(s)", CompensatorLabel(name) + ", Tustin $C(s)$"), 1);
    t.rows.push_back({CompensatorLabel(name), fmt::format("{:.6f}", c.dc_gain()), c.is_stable() ? "yes" : "no",
                      fmt::format("{:.0f}", c.agreement_limit_hz()), fmt::format("{:.1e}", c.tustin_cross_check())});
    ++ci;
  }
  const FigureFiles files = AddFigure(spec, ctx, &section);
  if (sv) {
    section.latex += EscapeLatex(CompensatorDesign(*sv, *ctx.study)) + "\n\n";
  } else {
    std::string design = "Loop " + a.loop + " (" + loop->source + "):";
    for (const Built& b : built) design += " " + b.choice.Describe() + ";";
    design.back() = '.';
    section.latex += EscapeLatex(design) + fmt::format(" At {:g} Hz.\n\n", rate);
  }
  section.latex += FigureLatex(files, "Delay compensators in discrete time and their Tustin equivalents" + (sv ? PaperFigure(*sv, 9) : std::string()) + ".",
                               a.id);
  section.latex += ToLatex(t);
  section.results = {{"loop", LoopJson(sv ? model::LoopDescription::FromServo(sv->Model(), sv->uncertainty) : *loop)},
                     {"compensators", std::move(compensators)}};
  section.note = fmt::format("{} compensators", ci);
  return section;
}

}  // namespace rths::report::detail
