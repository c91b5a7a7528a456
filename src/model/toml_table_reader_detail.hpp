#pragma once
/// @file
/// Reading TOML tables key by key with errors that name the file, line and key (loop files and
/// study files). Detail header: it exposes toml++, so only .cpp files include it.

#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

namespace rths::model::detail {

inline std::string Join(const std::vector<std::string>& items, const std::string& sep = ", ") {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

inline const char* TypeName(toml::node_type t) {
  switch (t) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

/// Reads the keys of one TOML table, remembering which were read, so that the rest can be
/// reported as unknown with their line.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string where, std::string file)
      : table_(table), where_(std::move(where)), file_(std::move(file)) {}

  [[noreturn]] void Fail(const toml::node& node, const std::string& key, const std::string& what) const {
    throw std::invalid_argument(fmt::format("{}:{}: key '{}' in {}: {}", file_, node.source().begin.line, key, where_, what));
  }
  [[noreturn]] void FailTable(const std::string& what) const {
    throw std::invalid_argument(fmt::format("{}:{}: {}: {}", file_, table_.source().begin.line, where_, what));
  }
  int line() const { return static_cast<int>(table_.source().begin.line); }

  const toml::node* Get(const std::string& key) {
    read_.insert(key);
    return table_.get(key);
  }
  std::optional<std::string> String(const std::string& key) {
    const toml::node* n = Get(key);
    if (!n) return std::nullopt;
    if (!n->is_string()) Fail(*n, key, fmt::format("expected a string, got {}", TypeName(n->type())));
    return n->value<std::string>();
  }
  std::optional<double> Number(const std::string& key) {
    const toml::node* n = Get(key);
    if (!n) return std::nullopt;
    if (!n->is_number()) Fail(*n, key, fmt::format("expected a number, got {}", TypeName(n->type())));
    const double v = *n->value<double>();
    if (!std::isfinite(v)) Fail(*n, key, "must be finite");
    return v;
  }
  std::optional<std::int64_t> Integer(const std::string& key) {
    const toml::node* n = Get(key);
    if (!n) return std::nullopt;
    if (!n->is_integer()) Fail(*n, key, fmt::format("expected an integer, got {}", TypeName(n->type())));
    return n->value<std::int64_t>();
  }
  std::optional<bool> Bool(const std::string& key) {
    const toml::node* n = Get(key);
    if (!n) return std::nullopt;
    if (!n->is_boolean()) Fail(*n, key, fmt::format("expected true or false, got {}", TypeName(n->type())));
    return n->value<bool>();
  }
  /// A string or an array of strings; an empty array is refused unless `allow_empty`.
  std::optional<std::vector<std::string>> StringList(const std::string& key, bool allow_empty = false) {
    const toml::node* n = Get(key);
    if (!n) return std::nullopt;
    if (n->is_string()) return std::vector<std::string>{*n->value<std::string>()};
    const toml::array* a = n->as_array();
    if (!a) Fail(*n, key, fmt::format("expected an array of strings, got {}", TypeName(n->type())));
    std::vector<std::string> out;
    for (const auto& e : *a) {
      if (!e.is_string()) Fail(e, key, fmt::format("expected an array of strings, found {} in it", TypeName(e.type())));
      out.push_back(*e.value<std::string>());
    }
    if (out.empty() && !allow_empty) Fail(*n, key, "must not be empty: name at least one");
    return out;
  }
  /// An array of numbers, or a table {start, stop, count} (linear spacing).
  std::optional<std::vector<double>> NumberList(const std::string& key) {
    const toml::node* n = Get(key);
    if (!n) return std::nullopt;
    if (n->is_number()) return std::vector<double>{*n->value<double>()};
    if (const toml::array* a = n->as_array()) {
      std::vector<double> out;
      for (const auto& e : *a) {
        if (!e.is_number()) Fail(e, key, fmt::format("expected an array of numbers, found {} in it", TypeName(e.type())));
        out.push_back(*e.value<double>());
      }
      if (out.empty()) Fail(*n, key, "must not be empty");
      return out;
    }
    if (const toml::table* t = n->as_table()) {
      TableReader r(*t, where_ + " key '" + key + "'", file_);
      const auto start = r.Number("start"), stop = r.Number("stop");
      const auto count = r.Integer("count");
      r.Finish({"start", "stop", "count"});
      if (!start || !stop || !count) Fail(*n, key, "a range needs start, stop and count: {start = 0.1, stop = 20, count = 200}");
      if (*count < 2 || *count > 100000) Fail(*n, key, fmt::format("count = {} must be in [2, 100000]", *count));
      if (!(*stop > *start)) Fail(*n, key, fmt::format("stop = {:g} must be > start = {:g}", *stop, *start));
      std::vector<double> out;
      for (std::int64_t i = 0; i < *count; ++i) out.push_back(*start + (*stop - *start) * static_cast<double>(i) / static_cast<double>(*count - 1));
      return out;
    }
    Fail(*n, key, fmt::format("expected a number, an array of numbers or {{start, stop, count}}, got {}", TypeName(n->type())));
  }
  /// Reports the first key that was not read as unknown.
  void Finish(const std::vector<std::string>& accepted) const {
    for (auto&& [k, node] : table_) {
      const std::string key(k.str());
      if (!read_.count(key))
        throw std::invalid_argument(fmt::format("{}:{}: unknown key '{}' in {} (accepted: {})", file_, k.source().begin.line, key,
                                                where_, Join(accepted)));
    }
  }

 private:
  const toml::table& table_;
  std::string where_;
  std::string file_;
  std::set<std::string> read_;
};

inline const toml::table& RequireTable(const toml::node& node, const std::string& key, const std::string& file) {
  if (const toml::table* t = node.as_table()) return *t;
  throw std::invalid_argument(fmt::format("{}:{}: key '{}': expected a table, got {}", file, node.source().begin.line, key,
                                          TypeName(node.type())));
}

}  // namespace rths::model::detail
