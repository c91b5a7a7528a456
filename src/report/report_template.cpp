#include "report/report_template.hpp"

#include <stdexcept>

namespace rths::report {

std::string FillTemplate(const std::string& templ, const std::map<std::string, std::string>& values) {
  static const std::string kOpen = "%%RTHS:";
  static const std::string kClose = "%%";
  std::string out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t start = templ.find(kOpen, pos);
    if (start == std::string::npos) break;
    const std::size_t end = templ.find(kClose, start + kOpen.size());
    if (end == std::string::npos) throw std::invalid_argument("report template: unterminated placeholder at offset " + std::to_string(start));
    const std::string name = templ.substr(start + kOpen.size(), end - start - kOpen.size());
    const auto it = values.find(name);
    if (it == values.end()) throw std::invalid_argument("report template: placeholder %%RTHS:" + name + "%% has no value");
    out += templ.substr(pos, start - pos);
    out += it->second;
    pos = end + kClose.size();
  }
  out += templ.substr(pos);
  return out;
}

}  // namespace rths::report
